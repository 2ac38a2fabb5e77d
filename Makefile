# The two commands of the README: `make demo` and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
EXTRAS_STAMP := $(VENV)/.installed-extras

.PHONY: setup demo test mutation clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# `make test` adds the optional extras so that their tests run: [ray] (sweeps and
# parallel evaluation, about 250 MB, docs/experiments.md) and [video] (MediaPipe and
# OpenCV, about 770 MB, docs/video.md); 25 to 45 s each with a warm pip cache.
# `make demo` needs neither.
$(EXTRAS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/pip install --quiet -e '.[test,ray,video]'
	touch $(EXTRAS_STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m apps.demo

# The suite runs on TEST_WORKERS processes (pytest-xdist), one a core: 5.6 min on 2 cores
# against 11 min in one process. TEST_WORKERS=0 runs it in this process.
TEST_WORKERS ?= 2

test: $(EXTRAS_STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS)

# Mutation testing over the core modules ([tool.mutmut] in pyproject.toml, docs/testing.md):
# tens of minutes on 2 cores, so not part of `make test` or CI. Survivors are listed at the
# end; the score is in mutants/mutmut-cicd-stats.json. MUTATION_JOBS=1 on a shared machine.
MUTATION_JOBS ?= 2
DEV_STAMP := $(VENV)/.installed-dev
$(DEV_STAMP): $(STAMP) pyproject.toml
	$(BIN)/pip install --quiet -e '.[test,dev]'
	touch $(DEV_STAMP)

mutation: $(DEV_STAMP)
	nice -n 15 $(BIN)/mutmut run --max-children $(MUTATION_JOBS)
	$(BIN)/mutmut export-cicd-stats
	$(BIN)/mutmut results

clean:
	rm -rf $(VENV) .cache mutants
