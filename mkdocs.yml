# The decloco manual: `make docs` builds it into site/; tests/test_docs.py fails on any warning.
site_name: decloco
site_description: Learn one decentralised per-joint controller that makes many modular robot bodies walk.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

# Everything a strict build should refuse: a page missing from the nav, a link to a missing
# page or to an anchor no heading makes, a link that leaves docs/.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started:
      - Quick start: quick-start.md
      - Installing: install.md
      - Command line: cli.md
  - Bodies and controllers:
      - Bodies: bodies.md
      - Generated bodies: generated-bodies.md
      - The MuJoCo model: model.md
      - Controllers: controllers.md
  - Measuring:
      - Why one episode is not a measurement: measurement.md
      - Evaluation: evaluation.md
      - Figures: figures.md
      - Video: video.md
  - Training:
      - Training: training.md
      - Adapting to a new body: adaptation.md
      - The run directory: run-directory.md
      - Experiment trackers: trackers.md
      - GPU backend: gpu.md
  - The study:
      - Reproduction study and report: study.md
      - Results: results.md
      - Fitness study: fitness-study.md
  - Developers:
      - Python API: python-api.md
      - Architecture: architecture.md
      - Benchmarks: benchmarks.md
