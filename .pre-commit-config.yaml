# The checks of `make test` before each commit, with the project's own tools
# (.venv, from `make test` or `pip install -e ".[dev]"`): nothing is fetched.
# Install once with `.venv/bin/pre-commit install`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (every app)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: import-linter
        name: the floors (import-linter)
        entry: .venv/bin/lint-imports
        language: system
        pass_filenames: false
        types: [python]
