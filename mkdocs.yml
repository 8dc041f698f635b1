site_name: casadi_wake
site_description: Robust, constrained wind-farm yaw set-points (wake steering) under uncertainty
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  /gen_pages.py
  /reference_pages.py
  /tutorials/*.py
not_in_nav: |
  /results/**/*.md

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true

# MathJax 3 served from the site itself (docs/gen_pages.py copies it from the docs extra):
# the equations render with no network
extra_javascript:
  - javascripts/mathjax-config.js
  - javascripts/mathjax/tex-mml-chtml.js
extra_css:
  - stylesheets/extra.css

plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_pages.py
  # the tutorials are executed by docs/gen_pages.py (once per version of their source and
  # the package's, cached in .cache/tutorials/) and rendered here from the executed notebooks
  - mkdocs-jupyter:
      include: ["tutorials/*.ipynb"]
      execute: false
      allow_errors: false
      include_source: true
      ignore_h1_titles: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
            filters: ["!^_"]

nav:
  - Home: index.md
  - Tutorials:
      - 1 The model: tutorials/t1_model.ipynb
      - 2 SCADA to scenarios: tutorials/t2_scada_to_scenarios.ipynb
      - 3 Tables and AEP for La Haute Borne: tutorials/t3_tables_aep.ipynb
      - 4 From a FLORIS farm YAML to a table: tutorials/t4_floris_yaml.ipynb
      - 5 The closed loop: tutorials/t5_closed_loop.ipynb
      - 6 A large farm on a Dask cluster: tutorials/t6_dask.ipynb
  - User guide:
      - The model: guide/model.md
      - Turbines, energy and FLORIS: guide/turbines_energy_floris.md
      - Robust set-points: guide/setpoints.md
      - SCADA, northing and scenarios: guide/scada.md
      - Lookup tables and case studies: guide/tables.md
      - Closed-loop control: guide/closed_loop.md
      - Performance: guide/performance.md
  - Concepts:
      - Equations and sign conventions: concepts/equations.md
      - Configuration reference: concepts/configuration.md
      - Output files: concepts/outputs.md
      - Reliability guarantees: concepts/reliability.md
      - How it is built: concepts/architecture.md
      - Modules: concepts/modules.md
  - Results: results/index.md
  - API reference:
      - casadi_wake: reference/casadi_wake.md
      - casadi_wake.wake: reference/wake.md
      - casadi_wake.wake.graph: reference/graph.md
      - casadi_wake.data: reference/data.md
      - casadi_wake.control: reference/control.md
      - casadi_wake.estimation: reference/estimation.md
      - casadi_wake.skill: reference/skill.md
      - casadi_wake.tables: reference/tables.md
      - casadi_wake.energy: reference/energy.md
      - casadi_wake.closedloop: reference/closedloop.md
      - casadi_wake.bridges: reference/bridges.md
      - casadi_wake.config: reference/config.md
      - casadi_wake.runs: reference/runs.md
      - casadi_wake.cli: reference/cli.md
