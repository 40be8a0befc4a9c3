site_name: vibro
site_description: A MuJoCo toolkit for impact (non-smooth) dynamics
docs_dir: docs
strict: true
validation:  # every link, page and anchor checked: a warning fails the strict build
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
hooks:
  - mkdocs_hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
nav:
  - Getting started: index.md
  - Commands:
      - cli/index.md
      - vibro simulate: cli/simulate.md
      - vibro replay: cli/replay.md
      - vibro model: cli/model.md
      - vibro sweep: cli/sweep.md
      - vibro figures: cli/figures.md
      - vibro compare: cli/compare.md
      - vibro map: cli/map.md
      - vibro continue: cli/continue.md
      - vibro basins: cli/basins.md
  - System files: system-files.md
  - The physics: physics.md
  - Studies:
      - Basins of attraction: basins.md
      - Hysteresis: hysteresis.md
      - Periodic orbits: orbits.md
      - Contact vs penalty: contact-vs-penalty.md
      - The contact atlas: contact-atlas.md
      - Quarter car with a bump stop: quarter-car-bump-stop.md
  - API reference: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions: [!relative $config_dir/mkdocs_hooks.py]
            docstring_style: null
            show_source: false
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: false
            merge_init_into_class: true
            members_order: source
            show_root_heading: true
            show_root_full_path: true
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
