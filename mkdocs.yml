# Documentation: `pip install ".[docs]" && mkdocs build --strict` (or `mkdocs serve`).
# Strict: a broken page link, anchor or API reference (a `:::` identifier that does not resolve)
# fails the build.
site_name: spinopt
site_description: Spin-rate and misalignment-budget design for spin-stabilised solid-rocket stages (NASA TR R-110), on CasADi
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Conventions: conventions.md
  - Models: models.md
  - R-110 derivation: r110-derivation.md
  - Validation: validation.md
  - Monte Carlo: montecarlo.md
  - Orbit: orbit.md
  - Native code and the cache: cache.md
  - Injection: injection.md
  - Provenance: provenance.md
  - API reference:
      - api/index.md
      - Results and statuses: api/results.md
      - Problem files and units: api/problem.md
      - Vehicle: api/vehicle.md
      - Simulation: api/simulation.md
      - Design: api/design.md
      - Monte Carlo: api/montecarlo.md
      - Study and plots: api/study.md
      - Code generation: api/codegen.md
      - Runtime: api/runtime.md
      - Command line: api/cli.md
      - Models: api/models.md
      - Orbit and trajectory: api/orbit.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences

# Math is typeset in the browser by MathJax (fetched from a CDN when a page is viewed); the page
# sources keep the TeX, which reads as plain text too.
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # griffe reads the package source statically from the repository top level.
          paths: [.]
          options:
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_if_no_docstring: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
