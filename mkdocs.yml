# The documentation site: `make docs` builds it into site/ (offline, strict). Pages in docs/, API
# pages from the numpydoc docstrings (mkdocstrings), the configuration reference generated from the
# schemas and conf/ (docs/hooks/config_reference.py), the figures and clips copied in from reports/.
site_name: zpolicy
site_description: Rational z-transform policies learned by imitation and regularised episodic natural actor-critic
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false
exclude_docs: |
  hooks/
theme:
  name: material
  font: false            # no Google Fonts: the site builds and reads offline
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
extra_css:
  - stylesheets/extra.css
hooks:
  - docs/hooks/reports.py
  - docs/hooks/config_reference.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
validation:
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Results (REPORT.md): reports/REPORT.md
  - Reproducing the paper: reproducing.md
  - Where things are: layout.md
  - Configuration: configuration.md
  - The paper's choices: choices.md
  - Control analysis: analysis.md
  - Studies and sweeps: studies.md
  - The library on arrays: library.md
  - Adding a plant: adding-a-plant.md
  - CI and result diffing: ci.md
  - Performance: performance.md
  - API reference:
      - api/index.md
      - zpolicy.policy: api/policy.md
      - zpolicy.controllers: api/controllers.md
      - zpolicy.exploration: api/exploration.md
      - zpolicy.imitation: api/imitation.md
      - zpolicy.estimators: api/estimators.md
      - zpolicy.rollout: api/rollout.md
      - zpolicy.learn: api/learn.md
      - zpolicy.history: api/history.md
      - zpolicy.step_rules: api/step_rules.md
      - zpolicy.parallel: api/parallel.md
      - zpolicy.learner_config: api/learner_config.md
      - zpolicy.certify: api/certify.md
      - zpolicy.analysis: api/analysis.md
      - zpolicy.linearise: api/linearise.md
      - zpolicy.references: api/references.md
      - zpolicy.state_feedback: api/state_feedback.md
      - zpolicy.gain_front: api/gain_front.md
      - zpolicy.policy_file: api/policy_file.md
      - zpolicy.demonstrators: api/demonstrators.md
      - zpolicy.streams: api/streams.md
      - zpolicy.plants: api/plants.md
      - zpolicy.gym: api/gym.md
      - zpolicy.render: api/render.md
