# The docs site: `make docs-site` (mkdocs build --strict, run by `make test`) writes
# build/site/; `mkdocs serve` previews it. Pages are docs/*.md; the paper's pages are the
# paper/ folder itself (docs/paper links to it), so each text has one home.
site_name: aoi-bench
site_description: AGV navigation under Adversarial Obstacle Injection, benchmarked
docs_dir: docs
exclude_docs: _ext/  # the docs build's own code, not pages
site_dir: build/site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - toc: {permalink: true}
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: sphinx
            members_order: source
            extensions: [docs/_ext/sphinx_roles.py]  # Sphinx roles -> links
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The environment: environment.md
  - Attacks: attacks.md
  - Defenses: defenses.md
  - Controllers and plugins: plugins.md
  - Suites and results: suites.md
  - Training and studies: training.md
  - Reproducibility and speed: reproducibility.md
  - The paper:
      - Artifacts, regenerated: paper/README.md
      - Fidelity to the paper: paper/FIDELITY.md
      - Table I: paper/table1.md
      - "Study: training recipe": paper/recipe.md
      - "Study: obstacle motion": paper/motion.md
      - "Study: ablation": paper/ablation.md
      - "Study: train x test attack": paper/transfer.md
      - "Study: ablation at the strong recipe": paper/ablation-strong.md
      - "Study: competence": paper/competence.md
  - Run folders: results.md
  - API reference: api.md
