# The documentation site: `mkdocs build --strict` (in .ci/run) or `mkdocs serve`.
# The reference pages under docs/reference/ are generated (python -m bfc_drake.cli.reference_pages);
# the API page reads the docstrings statically (mkdocstrings, griffe: no pydrake at build time).
site_name: bfc_drake
site_description: The balance-force controller of Hamze et al. 2022 for humanoids on compliant contacts, on Drake
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            docstring_style: google
            members_order: source
            filters: ["!^_"]
            # The docstrings document grouped parameters (`a, b: ...`), which griffe reads
            # as one unknown name; the signatures carry the types where there are any.
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
# Every link check at `warn`, so that --strict makes each an error: a link to a missing page or
# file, to a missing heading, an absolute link, a link that is no page or file, a page left out
# of the nav.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  links:
    not_found: warn
# results.md: the page the results had, now a stub that points at results/index.md.
not_in_nav: |
  /results.md

nav:
  - Home: index.md
  - Guide:
      - Installation: installation.md
      - Command line: command_line.md
      - Scenarios: scenarios.md
      - Motion and contact events: motion.md
      - Batches on Dask: batches.md
      - Run outputs: run_outputs.md
      - Composing a diagram: composing.md
      - Package layout: layout.md
      - Design decisions: design_decisions.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario: reference/scenario.md
      - API: reference/api.md
  - Design:
      - Architecture: architecture.md
      - Compliant shear: compliant_shear.md
      - Modelling notes: modelling_notes.md
      - Errata: appendix_errata.md
  - Results:
      - "Summary": results/index.md
      - "The paper's scenarios": results/paper_scenarios.md
      - "The paper in one command": results/reproduce.md
      - "Contact models": results/contacts.md
      - "Internal forces and the split": results/internal_forces.md
      - "The constrained BFC": results/constrained.md
      - "The MPC BFC": results/mpc.md
      - "Moving references": results/moving_references.md
      - "Scenario (d)": results/scenario_d.md
      - "Scenario (e)": results/scenario_e.md
      - "Scenario (f)": results/scenario_f.md
      - "The push atlas": results/atlas.md
      - "Other robots": results/robots.md
      - "Performance": results/performance.md
      - "Set-up time": results/setup_time.md
      - "Other measurements": results/other.md
