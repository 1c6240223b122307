# `pre-commit install` (pre-commit from your own environment) runs the checks `make test` starts with on every
# commit, with the tools of the project's venv (`source tools/env.sh` first); nothing is downloaded.
repos:
  - repo: local
    hooks:
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: system
        types: [python]
      - id: ruff
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: mypy
        name: mypy (pyproject.toml's files)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
