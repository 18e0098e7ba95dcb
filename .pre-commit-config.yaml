# The house tooling of .ci/run, on each commit: `pip install pre-commit && pre-commit install`.
# Local hooks: they run the versions pinned in pyproject.toml's `test` extra, from the venv.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy (python/spill_hls, settings in pyproject.toml)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: clang-format
        name: clang-format --dry-run -Werror
        entry: clang-format --dry-run -Werror
        language: system
        files: ^(cpp/|hls_templates/firmware/|python/spill_hls/hls/backends/).*\.(h|hpp|cpp)$
