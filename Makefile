# hrc: the two set-up commands are `make book` and `make test`; both install what they need.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
JOBS   ?= 2
export PYTHONHASHSEED := 0
# One BLAS/OpenMP thread per process: the trials' matrices are small, the study runs one worker process per
# core, and results then do not depend on the thread count. Results are byte-identical on one machine and
# BLAS; another CPU's BLAS kernel rounds differently (README "Reproducibility"; OPENBLAS_CORETYPE picks one).
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: test book lab study bench clean install chromium lint cross-machine

install: $(STAMP)

# A stamp file makes the install idempotent: it is redone only when the pins or the package change.
$(STAMP): requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@echo "install 1/3: pip"
	$(BIN)/python -m pip install --upgrade pip
	@echo "install 2/3: the pinned requirements (about 2.6 GB into $(VENV); pip lists each package)"
	$(BIN)/python -m pip install -r requirements.txt
	@echo "install 3/3: the hrc package (editable)"
	$(BIN)/python -m pip install --no-deps --no-build-isolation -e .
	touch $(STAMP)
	@echo "install: done ($$(du -sh $(VENV) | cut -f1) in $(VENV))"

# Headless Chromium for the browser tests (Debian package), installed only when missing.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium for the browser tests"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

# Lint: ruff (rules in pyproject.toml) over the library, the tests and the chapters' code cells (ruff reads
# .ipynb), and notebooks stored without outputs.
lint: $(STAMP)
	$(BIN)/ruff check hrc tests chapters
	$(BIN)/python -m pytest -q -p no:cacheprovider tests/test_notebooks.py -k clean

# --dist loadfile: a file's tests (and its module fixtures: a wheel, a study) stay on one worker;
# --no-loadscope-reorder: the files start in tests/conftest.py's order, the costliest first (SLOW_FIRST).
# The chapters of NBMAKE_ELSEWHERE run top to bottom in tests/test_page_clean.py, which also scans their
# outputs, so nbmake does not execute them a second time (that test holds this list to its own).
NBMAKE_ELSEWHERE := chapters/01_hybrid_cell.ipynb chapters/08_emotion_and_transparency.ipynb chapters/11_performance.ipynb
test: $(STAMP) chromium lint
	$(BIN)/python -m pytest -q -p no:cacheprovider tests --nbmake chapters -n $(JOBS) --dist loadfile --no-loadscope-reorder \
	  --ignore=tests/benchmarks $(addprefix --ignore=,$(NBMAKE_ELSEWHERE))

# The checks that hold across machines (shipped tables within the measured tolerance, the installed
# package's study, chapter 10), run under another BLAS kernel: CI runs them with
# CROSS_KERNEL after `make test` (Sandybridge on x86-64, ARMV8 on aarch64: a kernel other than the CPU's
# own). The spread they use: python -m hrc.study.reproducibility measure.
CROSS_KERNEL ?= $(if $(filter aarch64 arm64,$(shell uname -m)),ARMV8,Sandybridge)
CROSS_TESTS := tests/test_study_asset.py tests/test_study.py::test_shipped_model_is_the_calibration_of_the_shipped_study \
	tests/test_packaging.py::test_installed_hrc_runs_the_study chapters/10_user_study.ipynb
cross-machine: $(STAMP)
	OPENBLAS_CORETYPE=$(CROSS_KERNEL) $(BIN)/python -m pytest -q -p no:cacheprovider $(CROSS_TESTS) --nbmake \
	  -n $(JOBS) --dist loadfile --no-loadscope-reorder

book: $(STAMP)
	$(BIN)/python -m sphinx -b html -q hrc_book _build/html
	$(BIN)/python -m hrc.book.booktools check _build/html
	@echo "book: _build/html/index.html"

# The student edition: the chapters without their solutions (_build/student/chapters) and a book of
# them (_build/student/html, sphinx-exercise's hide_solutions), checked like the book and for solution text.
.PHONY: student
student: $(STAMP)
	$(BIN)/python -m hrc.book.booktools student _build/student
	@echo "student: _build/student/chapters/*.ipynb, _build/student/html/index.html"

# JupyterLab on the student edition (_build/lab/student: no solutions, plain Jupyter markdown, written first
# if missing or stale, a student's edited notebook kept); EDITION=instructor serves a copy with the solutions.
# Never chapters/. On 127.0.0.1 only; --allow-root is added when run as root; prints the URL with its token.
LAB_PORT ?= 8888
EDITION ?= student
lab: $(STAMP)
	$(BIN)/python -m hrc.book.lab --port $(LAB_PORT) --edition $(EDITION)

study: $(STAMP)
	$(BIN)/python -m hrc study --out out/study

bench: $(STAMP)
	$(BIN)/python -m pytest -q -p no:cacheprovider tests/benchmarks --benchmark-only -m "not slow or slow" -s

clean:
	rm -rf _build out .pytest_cache .hypothesis .benchmarks hrc_book/_static/mathjax
	find . -path ./.venv -prune -o -name __pycache__ -prune -exec rm -rf {} +
