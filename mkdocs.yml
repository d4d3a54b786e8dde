# The documentation site: `mkdocs build --strict` (CI, .ci/run) or `mkdocs serve`.
# The front page is README.md and the results pages live in results/: docs/hooks.py adds
# them to the site and rewrites the links between them and docs/.
site_name: hfbench
site_description: A benchmark of RL from expert feedback, discrete against continuous, steering against head direction
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
    - navigation.top
    - search.highlight
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Manual:
      - Usage: usage.md
      - Scenarios and conditions: scenarios.md
      - Trainers: trainers.md
      - A person in the loop: human-in-the-loop.md
      - Metrics and thresholds: metrics-and-thresholds.md
      - The ecosystem's conventions: ecosystem.md
  - Inside:
      - Architecture: architecture.md
      - Guided tour: tour.md
      - Design notes: design-notes.md
  - Results:
      - Results: results/README.md
      - Report: results/report.md
