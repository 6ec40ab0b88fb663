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
  - Getting started:
      - What this is: overview.md
      - Running scenarios: running.md
      - Seeing a run (the viewer): viewer.md
  - The system:
      - The model: model.md
      - Ground and friction laws: beyond.md
      - The controller: design.md
      - Guidance (path following): path-following.md
      - Obstacle-aided locomotion: obstacles.md
      - Reproducing the paper: paper.md
  - Tasks:
      - Sweeps: sweeps.md
      - Fitting to a record: fitting.md
  - FMI and SSP:
      - Interfaces: interfaces.md
      - Other tools: tools.md
  - Performance: performance.md
  - Reliability rules: reliability.md
  - Known limits: limits.md
  - Development:
      - Development: development.md
      - Architecture: architecture.md
      - Tests: tests.md
      - Design decisions:
          - decisions/index.md
          - decisions/evidence-file.md
          - decisions/one-variable-table.md
          - decisions/gauss-seidel.md
          - decisions/declared-skips.md
          - decisions/fit-budget.md
