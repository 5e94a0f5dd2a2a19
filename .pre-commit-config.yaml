# pre-commit install   # then ruff and mypy run on every commit (the same gate as `make lint`)
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff
        entry: python -m ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy
        entry: python -m mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: schemas-published
        name: docs/schema matches src/robocage/schema
        entry: python -c "import filecmp,glob,os,sys; a=sorted(glob.glob('src/robocage/schema/*.json')); sys.exit(any(not filecmp.cmp(f, os.path.join('docs/schema', os.path.basename(f)), shallow=False) for f in a))"
        language: system
        files: schema/.*\.json$
        pass_filenames: false
