"""The workflow layer, above analysis and below the CLI: what runs suites, checks the git
tree and prints progress to make an artifact (the paper's Table I and figures, a training
study's tables), using the harness to run and the analysis to tabulate."""
