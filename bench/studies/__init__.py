"""Research studies built on the harness: the paper's experiments, the ablation, run comparisons, scaling.

Nothing in the shipped harness (:mod:`bench.run`, :mod:`bench.harness`, :mod:`bench.report`) imports these.
"""
