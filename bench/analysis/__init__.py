"""The analysis layer: statistics, tables, figures, reports, exports and the paper's
artifacts, all from run folders."""
