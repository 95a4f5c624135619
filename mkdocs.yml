site_name: hierbench
site_description: >-
  A benchmark harness for hierarchical decision making with structured lower-level policies
# repo_url: https://github.com/OWNER/hierbench   # set it, and the links to committed files
# (reports/reference/...) point there on the site (docs/hooks/repo_links.py)
docs_dir: docs
exclude_docs: |
  /hooks/
extra:
  repo_branch: main

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/hooks/repo_links.py
  - docs/hooks/roles.py

# --strict fails on every warning: a link to a docs page or an anchor that does not exist,
# a page missing from the nav, a docstring griffe cannot read. Links that leave docs/ for a
# repository file are checked by the hook above and by tests/test_docs.py.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  links:
    not_found: warn

markdown_extensions:
  - admonition
  - tables
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: !relative $config_dir
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            heading_level: 2

nav:
  - Home: index.md
  - Guide:
      - Using it: guide/using.md
      - Experiment files: guide/experiments.md
      - Stages, caching and resuming: guide/stages.md
      - Same numbers on every machine: guide/kernels.md
      - Checks, faults and pruning: guide/store.md
      - Tuning: guide/tuning.md
      - Where results and reports go: guide/results.md
      - Running on a Ray cluster: guide/cluster.md
      - The whole paper in one command: guide/paper.md
      - Benchmarks: guide/benchmarks.md
      - Layout: guide/layout.md
  - Tasks:
      - Tasks and experiments: tasks/index.md
      - AV rebalancing: tasks/av.md
      - SCIM: tasks/scim.md
      - Robot navigation: tasks/robot.md
      - LQR: tasks/lqr.md
      - Planted: tasks/planted.md
      - Shelf: tasks/shelf.md
  - Methods: methods.md
  - Extending: extending.md
  - Results:
      - Reference reports: results/index.md
      - What the main tables show: results/main-tables.md
      - The terminal-cost baselines: results/terminal-cost.md
      - Why AV differs from the paper: results/why-av.md
      - Data efficiency: results/data-efficiency.md
      - What the ablations show: results/ablations.md
      - The robustness tables: results/robustness.md
      - The sensitivity and scaling figures: results/sensitivity.md
      - AV on the public cities: results/av-cities.md
      - SCIM on the public presets: results/scim-presets.md
      - "Where it goes wrong: held-out imitation": results/heldout.md
  - API reference:
      - bench: reference/bench.md
      - bench.core: reference/core.md
      - bench.spec: reference/spec.md
      - bench.engine: reference/engine.md
      - bench.storage: reference/storage.md
      - bench.reporting: reference/reporting.md
      - tasks: reference/tasks.md
      - methods.structured: reference/methods.md
