site_name: snake-cosim
site_description: FMI 2.0 / SSP 1.0 co-simulation of a serpentine snake robot
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features:
    - navigation.sections
markdown_extensions:
  - tables
  - toc:
      permalink: true
nav:
  - Home: index.md
  - What this is: overview.md
  - The model: model.md
  - Running scenarios: running.md
  - Other tools: tools.md
  - Interfaces: interfaces.md
  - Sweeps: sweeps.md
  - Beyond the paper: beyond.md
  - Path following: path-following.md
  - Obstacle-aided locomotion: obstacles.md
  - Fitting to a record: fitting.md
  - Reproducing the paper: paper.md
  - Controller design: design.md
  - Architecture: architecture.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Tests: tests.md
  - Known limits: limits.md
