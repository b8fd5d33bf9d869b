site_name: robofdc
site_description: Model-based fault diagnosis and fault-tolerant control of robot manipulators
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false

theme:
  name: material
  font: false          # no Google Fonts: the site works offline, from site/index.html
  features:
    - navigation.sections
    - content.code.copy
    - search.highlight

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - tools/griffe_sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: true

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

nav:
  - Home: index.md
  - Tutorials:
      - Your own observer: tutorials/own-observer.md
      - Your own robot: tutorials/own-robot.md
      - A recorded log: tutorials/recorded-log.md
  - Guides:
      - Architecture: architecture.md
      - Method (observers, diagnosis): method.md
      - Method (control): method-control.md
      - Diagnosis: diagnosis.md
      - Campaigns: campaign.md
      - Report: report.md
      - Models and logs: models-and-logs.md
      - Other robots: robots.md
      - Friction: friction.md
      - Identification: identification.md
      - MuJoCo: engines.md
  - API reference:
      - robofdc.observers: api/observers.md
      - robofdc.sim: api/sim.md
      - robofdc.diagnosis: api/diagnosis.md
      - robofdc.diagnosis.detectability: api/detectability.md
      - robofdc.control: api/control.md
      - robofdc.robots: api/robots.md
      - robofdc.friction: api/friction.md
      - robofdc.identify: api/identify.md
      - robofdc.engines: api/engines.md
      - robofdc.dynamics: api/dynamics.md
      - robofdc.faults: api/faults.md
      - robofdc.trajectory: api/trajectory.md
      - robofdc.features: api/features.md
      - robofdc.window_features: api/window_features.md
      - robofdc.classify: api/classify.md
      - robofdc.detection: api/detection.md
      - robofdc.logs: api/logs.md
      - robofdc.bags: api/bags.md
      - robofdc.calibration: api/calibration.md
      - robofdc.persist: api/persist.md
      - robofdc.campaign: api/campaign.md
      - robofdc.scenario: api/scenario.md
      - robofdc.config: api/config.md
      - robofdc.experiments: api/experiments.md
      - Foundations:
          - robofdc.errors: api/errors.md
          - robofdc.params: api/params.md
          - robofdc.io: api/io.md
          - robofdc.cluster: api/cluster.md
          - robofdc.seeds: api/seeds.md
          - robofdc.fuzzy: api/fuzzy.md
          - robofdc.gaussian_svm: api/gaussian_svm.md
          - robofdc.robot_rules: api/robot_rules.md
          - robofdc.provenance: api/provenance.md
          - robofdc.report: api/report.md
