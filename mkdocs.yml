site_name: trajopt
site_description: Coordinated trajectory planning for free-floating space robots by optimisation
docs_dir: docs
exclude_docs: |
  hooks.py
site_dir: site
strict: true
theme:
  name: readthedocs
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your own robot: own-robot.md
  - Tasks and scenarios: tasks.md
  - Solvers: solvers.md
  - Experiments and configs: experiments.md
  - Results: results.md
  - The model and its conventions: model.md
  - Performance: performance.md
  - Verification: verification.md
  - Reliability: reliability.md
  - API reference: api.md
  - Changelog: changelog.md
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
