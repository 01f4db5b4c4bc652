# pre-commit hooks: the same checks as `make test`, run with the project's venv tools.
# Install once with: .venv/bin/pip install pre-commit && .venv/bin/pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
      - id: mypy
        name: mypy --strict (src)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: import-linter
        name: import-linter contracts
        entry: .venv/bin/lint-imports
        language: system
        pass_filenames: false
        types: [python]
