site_name: geodesy
site_description: Maximum-likelihood 3-D similarity and deformation analysis of station networks
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, search.highlight, content.code.copy]
nav:
  - Home: index.md
  - Library:
      - Python API and conventions: python-api.md
      - Options: options.md
      - Deformation analysis: deformation.md
      - Full covariance: full-covariance.md
      - Photogrammetry: photogrammetry.md
      - Station files: station-files.md
      - Station time series: time-series.md
      - Many problems and scaling out: scaling.md
      - API reference: reference.md
  - Command line: cli.md
  - Service:
      - REST service: rest.md
      - HTTP reference: http-api.md
      - Monitoring networks: monitoring.md
      - Operating the service: operating.md
  - Results and benchmarks:
      - Results on the seed data: results.md
      - Benchmarks: benchmarks.md
      - Experiments: EXPERIMENTS.md
  - Layout of the code: layout.md
hooks:
  - tools/mkdocs_openapi.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            heading_level: 2
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
