site_name: robocage
site_description: Least-robot cooperative manipulation by certified robust caging
docs_dir: docs
strict: true
theme:
  name: material
nav:
  - Home: index.md
  - Design: design.md
  - Vocabulary: vocabulary.md
  - Output schemas: schemas.md
  - Guides:
      - Shapes and meshes: shapes.md
      - Sweeps and clusters: sweeps.md
      - Gymnasium environment: envs.md
      - The section on a slope: slope-section.md
      - Worlds and the whole task: worlds.md
  - API reference:
      - Shapes: api/shapes.md
      - Planner: api/planner.md
      - Caging test: api/cspace.md
      - Terrain: api/terrain.md
      - Worlds and tasks: api/world.md
      - Simulation: api/sim.md
      - Environment: api/envs.md
      - Experiments: api/experiments.md
      - Results, JSON and errors: api/core.md
  - Changelog: changelog.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            docstring_options:
              warn_unknown_params: false
            extensions:
              - docs/_griffe_deprecated.py:HideDeprecated
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
exclude_docs: |
  schema/
  _griffe_deprecated.py
validation:
  links:
    not_found: warn
    unrecognized_links: info
