# pre-commit (https://pre-commit.com), for those who use it: `pip install pre-commit && pre-commit install`.
# The hooks run the ruff (lint and format) and mypy of your environment (the test extra pins them), with the settings
# of pyproject.toml: the same checks .ci/run makes.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy
        entry: mypy   # the files of [tool.mypy] in pyproject.toml, as a whole
        language: system
        types_or: [python, pyi]
        pass_filenames: false
