# Hooks from the project's own environment (make .venv/.test; then `pre-commit install`):
# hook repositories are not fetched, every hook is `repo: local` and runs what make test runs.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: lint-imports
        name: import contracts (pyproject.toml, [tool.importlinter])
        entry: .venv/bin/lint-imports
        language: system
        pass_filenames: false
        types: [python]
      - id: mypy
        name: mypy (pyproject.toml, [tool.mypy])
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
