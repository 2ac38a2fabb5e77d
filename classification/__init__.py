"""Time-series classification front end: which manipulation task does a demonstration show?

Modules: :mod:`.demonstration` (format, readers, writers, validation), :mod:`.synthesize`
(seeded realistic demonstrations), :mod:`.dtw` (numba DTW kernels and exact pruned k-NN),
:mod:`.classifiers` (sktime classifiers: SVM, TSF, MiniRocket, DTW-kNN), :mod:`.evaluate`
(the thesis's evaluation), :mod:`.model_io` (model files), :mod:`.benchmark` (archives).
"""
