# The documentation site: `make docs` (mkdocs build --strict: any warning fails the build).
site_name: trajext-gym
site_description: Gymnasium environments where a policy designates the waypoints of an iteratively extended robot trajectory (Kawabata 2016).
docs_dir: docs
site_dir: site
theme:
  name: mkdocs

nav:
  - Home: index.md
  - Usage: usage.md
  - Method: method.md
  - Architecture: ARCHITECTURE.md
  - Results: results/README.md
  - RL Zoo: zoo.md
  - Ray: ray.md
  - Release: release.md
  - Measured figures: figures.md
  - API reference:
      - Core: api/core.md
      - Environments: api/envs.md
      - Agents: api/agents.md

markdown_extensions:  # (toc, tables and fenced_code are MkDocs' defaults)
  - toc:
      permalink: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # The docstrings document several parameters in one Args entry ("a, b, c: ...") and
            # leave the types to the annotations: griffe's warnings on both are turned off.
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
