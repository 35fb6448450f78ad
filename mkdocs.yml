site_name: kinverse
site_description: Inverse kinematics of robot manipulators, with the singularity-robust CLIK scheme
docs_dir: docs
site_dir: build/site
strict: true
nav:
  - Home: index.md
  - Conventions: conventions.md
  - Errors: errors.md
  - Robots and whole-robot models: model.md
  - Closed-loop IK: clik.md
  - Solvers and joint paths: solve.md
  - Closed forms: analytic.md
  - Closed-form IK: analytic.md
  - Several frames, task priority: priority.md
  - Reachability: reachability.md
  - Reliability: reliability.md
  - The paper's experiments: paper.md
  - Installing: install.md
  - The viewer: viewer.md
  - API reference:
      - kinverse: api/kinverse.md
      - Robots and models: api/model.md
      - Closed-loop IK: api/clik.md
      - Solvers: api/solve.md
      - Reachability: api/reach.md
      - Paper and plots: api/paper.md
      - Viewer: api/viewer.md
validation:
  omitted_files: info
  absolute_links: info
  unrecognized_links: warn
  not_found: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
