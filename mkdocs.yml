site_name: geofence_mujoco
site_description: The Möbius-transformation geofence law of Singh & Jain on a MuJoCo two-wheeled robot
docs_dir: docs
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - content.code.copy
    - content.tabs.link
    - search.highlight
    - toc.follow
  palette:
    - scheme: default
      primary: indigo
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/brightness-4, name: light mode}

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.tabbed:
      alternate_style: true
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial: tutorial.md
  - Guide:
      - Scenario files: scenarios.md
      - Python API: python-api.md
      - Video: video.md
      - Watching it live: viewer.md
      - Safety of your files and input limits: safety.md
  - Theory:
      - Concepts and the paper: concepts.md
      - The robot and the physics: robot.md
      - Containment in the physical loop: containment.md
      - The CBF-QP comparison law: cbf.md
  - Results:
      - Evidence: evidence.md
      - Benchmarks and timings: benchmarks.md
  - Gymnasium env and the shield: gym.md
  - Scale:
      - Sweeps, executors, maps: scale.md
      - Sweep file format: sweep-files.md
  - Reference:
      - Command line: reference/cli.md
      - Exit codes: reference/exit-codes.md
      - Scenario keys: reference/yaml.md
      - Outputs (summary.json, check --json, log.csv): reference/outputs.md
      - Python API: reference/api.md
  - Development: development.md
