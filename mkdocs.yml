# The rotorjax documentation site: `mkdocs build --strict` (tests/docs/test_docs.py runs it).
# Everything it needs is local: the theme's own assets, KaTeX vendored under
# docs/javascripts/katex, no web fonts, no CDN (the build and the viewer may be offline).
site_name: rotorjax
site_description: Batched, differentiable nonlinear dynamics of a Jeffcott rotor on a taut elastic wire, in JAX.
docs_dir: docs
strict: true

theme:
  name: material
  font: false # no Google Fonts: the system's fonts
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      accent: indigo

exclude_docs: |
  /gen_pages.py
  /notebook_cache.py
  /javascripts/katex/README

hooks:
  - docs/gen_pages.py

plugins:
  - search
  - mkdocs-jupyter:
      # the hook (docs/gen_pages.py) hands it the notebooks already executed, at reduced size,
      # from the cache of docs/notebook_cache.py
      execute: false
      include: ["*.ipynb"]
      include_source: false
      ignore_h1_titles: true # the titles of the nav
      cache: false # nothing written into the repository
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            show_source: false
            show_bases: false
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
            filters: ["!^_"]
            heading_level: 2

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true

extra_javascript:
  - javascripts/katex/katex.min.js
  - javascripts/katex/contrib/auto-render.min.js
  - javascripts/katex-init.js

extra_css:
  - javascripts/katex/katex.min.css

extra:
  generator: false # no "Made with Material" link off the site

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Models and equations: models.md
  - Guides:
      - One rotor: guides/one-rotor.md
      - Atlases: guides/atlases.md
      - Spec reference: guides/spec-reference.md
      - Bifurcations, basins, run-up: guides/sweeps.md
      - Periodic orbits and continuation: guides/orbits.md
      - Identification: guides/identification.md
      - Performance: guides/performance.md
      - Running on a cluster: guides/cluster.md
  - Notebooks:
      - One rotor: notebooks/01_one_rotor.ipynb
      - Atlases and bifurcations: notebooks/02_atlases_and_bifurcations.ipynb
      - Identification: notebooks/03_identification.ipynb
      - Interactive exploration: notebooks/04_interactive.ipynb
  - Reproducing the paper:
      - Overview: reproducing.md
      - The claims, one by one: REPRODUCTION.md
  - Command line: cli.md
  - API reference:
      - Overview: api/index.md
      - Models: api/models.md
      - Engine: api/engine.md
      - Analysis: api/analysis.md
      - Orbits: api/orbits.md
      - Studies: api/studies.md
      - Identification: api/identification.md
      - Input and output: api/io.md
      - The seed paper: api/paper.md
      - Plots: api/plot.md
