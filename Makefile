# The two commands of the README: `make demo` and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
VIDEO_STAMP := $(VENV)/.installed-video

.PHONY: setup demo test clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# `make test` adds the [video] extra (MediaPipe, OpenCV: about 15 s into the set-up's venv,
# docs/video.md), so that the video front end's tests run; `make demo` does not need it.
$(VIDEO_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e '.[test,video]'
	touch $(VIDEO_STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m apps.demo

test: $(VIDEO_STAMP)
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) .cache
