# The documentation site: `make docs` builds it into site/, offline, failing on any warning.
site_name: heliotrope
site_description: Fast, validated simulation and GNC for agile small spacecraft with articulating solar arrays
docs_dir: docs
strict: true
exclude_docs: |
  _griffe/
theme:
  name: readthedocs
  navigation_depth: 3
nav:
  - Home: index.md
  - User guide: guide.md
  - Scenario format: scenario.md
  - Command line: cli.md
  - Monte Carlo: monte-carlo.md
  - Python API: python-api.md
  - API reference:
      - heliotrope: api/heliotrope.md
      - heliotrope.mission: api/mission.md
      - heliotrope.mc: api/mc.md
      - heliotrope.dynamics and model: api/dynamics.md
      - heliotrope.env and orbit: api/env.md
      - heliotrope.hw: api/hw.md
      - heliotrope.fsw: api/fsw.md
      - heliotrope.report and metrics: api/report.md
      - heliotrope.examples: api/examples.md
  - Corrections to the paper: errata.md
  - Architecture: architecture.md
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - fenced_code
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: google
            force_inspection: true   # the compiled heliotrope._native classes are documented from the module
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_if_no_docstring: false
            filters: public            # each module's __all__
            extensions:
              - docs/_griffe/hide_dunders.py:HideDunders
            heading_level: 2
