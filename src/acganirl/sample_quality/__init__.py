"""How close a run's virtual expert samples D_vir come to held-out expert demonstrations (``acganirl samples``).

``two_sample``: MMD with a permutation p-value, a classifier two-sample test, nearest-neighbour distance;
``run_sets``: a run's training, held-out and virtual pairs; ``report``: the table and the figure;
``record``: what a run's D_vir measured, kept in its folder for a later report.
"""

from acganirl.sample_quality.report import SampleRow, sample_rows, write_report
from acganirl.sample_quality.run_sets import RunSets, load_run_sets

__all__ = ["RunSets", "SampleRow", "load_run_sets", "sample_rows", "write_report"]
