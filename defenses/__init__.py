"""Built-in defenses (plugins of :mod:`bench.harness.defenses`, which names them).

- ``consistency``: world-frame temporal consistency (a box moving too fast is flagged);
- ``popin``: a box appearing inside space already seen free is flagged;
- ``scan``: a box that the independent range scan sees through is flagged;
- ``all``: the maximum of the three scores.
"""
