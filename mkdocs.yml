# The documentation site: `python3 -m pip install -e ".[docs]" && python3 -m mkdocs build --strict`
# (.ci/run builds it; tests/test_docs.py checks it builds with warnings as errors). Pages live in docs/;
# docs/reference/cli.md and the port tables of docs/reference/contract.md are generated (`python3 -m orchestrator docs`).
site_name: sftc-cosim
site_description: FMI co-simulation of stiffness-fault-tolerant control of elastic actuators (MACCEPA, +SPEA)
docs_dir: docs
site_dir: build/site
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - Swap in your own FMU: guides/swap-an-fmu.md
      - Run any FMU: guides/run-any-fmu.md
      - Use our FMUs in your tool: guides/use-our-fmus.md
      - Other hosts and platforms: guides/platforms.md
      - Export SSP and one FMU: guides/export-ssp-and-fmu.md
      - Deploy the controller in C: guides/deploy-in-c.md
      - Campaigns on Dask: guides/dask.md
      - FMI 3.0: guides/fmi3.md
      - Test your controller in CI: guides/test-your-controller-in-ci.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario files: reference/scenario-format.md
      - Expectations ([expect]): reference/expectations.md
      - Campaign files: reference/campaign-format.md
      - Results: reference/results.md
      - Component contract: reference/contract.md
      - Native FMUs: reference/native-fmus.md
      - Errors: reference/errors.md
      - Reliability: reference/reliability.md
  - Theory:
      - How the master steps: theory/master.md
      - The compiled stepping core: theory/stepping-core.md
      - The 1 ms configuration: theory/one-ms-configuration.md
      - The +SPEA: theory/spea.md
      - Choices the paper leaves open: theory/choices.md
      - Fault detection and the report: theory/detection.md
      - Filters: theory/filters.md
      - Interaction stiffness and passivity: theory/interaction.md
      - Lever (Figs. 11-12): theory/lever.md
  - Results against the paper: results-vs-paper.md
  - Performance: performance.md
  - Tests: testing.md
  - Architecture: architecture.md
