.PHONY: test lint format type bench
test:
	python -m pytest -q
lint:
	ruff check liftmj tests scripts
format:
	ruff format liftmj tests scripts
type:
	mypy liftmj
bench:
	python scripts/bench.py
