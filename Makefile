# Two entry points: `make demo` and `make test`. Both build .venv and make sure a usable libLLVM is present.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: demo test lint llvm clean

demo: $(STAMP) llvm
	$(BIN)/claybench demo --overwrite

test: $(STAMP) llvm
	$(BIN)/ruff check .
	@# pytest exits 5 when it collected no tests: that alone is not a failure.
	$(BIN)/python -m pytest -q --durations=15 || [ $$? -eq 5 ]

lint: $(STAMP)
	$(BIN)/ruff check .

llvm:
	@bash scripts/ensure_llvm.sh

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
