site_name: rhubm-qp
site_description: Human-like arm motion from hand trajectories
docs_dir: docs
site_dir: site
strict: true
theme:
  name: readthedocs
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model and its conventions: model.md
  - Predicting from a hand path: predicting.md
  - Evaluating methods: evaluating.md
  - Your own lab's data: lab_data.md
  - Writing a criterion, task, limit or recipe: extending.md
  - The learned prior and cross-validation: prior.md
  - The analyses: analyses.md
  - OpenSim and MuJoCo: opensim-mujoco.md
  - Running on a cluster: cluster.md
  - Bad input and exit codes: bad-input.md
  - Contributing: contributing.md
  - Internal interfaces: internals.md
  - API reference:
      - api/index.md
      - The body: api/body.md
      - Criteria and weights: api/criteria.md
      - Tasks and limits: api/terms.md
      - The IK core: api/ik.md
      - The learned prior: api/prior.md
      - Data sets and readers: api/datasets.md
      - Evaluation and analyses: api/evaluate.md
      - Reports: api/report.md
      - Exceptions: api/exceptions.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_submodules: false
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
