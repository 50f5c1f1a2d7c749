# The documentation site: docs/ plus an API reference from the docstrings (docs/api/).
# `make docs` builds it with --strict (a warning, such as a broken link or a name that no longer
# exists, fails the build) into out/site; `make test` runs it first.
site_name: manta
site_description: Crafts as trees of parts, traced into one symbolic tick.
docs_dir: docs
site_dir: out/site
strict: true
exclude_docs: |
  make_pictures.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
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
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Model files: models.md
  - The tick's contract: interfaces.md
  - Estimation and control: estimation.md
  - Joints and tethers: articulation.md
  - FMU export: fmu.md
  - PX4 and ArduPilot SITL: sitl.md
  - Scenarios (missions, wind, faults): scenarios.md
  - Testing autopilots with pytest: testing.md
  - API reference:
      - manta: api/manta.md
      - manta.parts and manta.fields: api/parts.md
      - manta.stepping and manta.runtime: api/stepping.md
      - manta.estimation, manta.control, manta.fit: api/estimation.md
      - manta.campaign: api/campaign.md
      - fmu: api/fmu.md
      - bridge: api/bridge.md
