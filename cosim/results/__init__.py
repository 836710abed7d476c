"""What a run leaves: its [[checks]] evaluated (:mod:`.checks`) and its files (:mod:`.files`)."""

from .checks import STATS, evaluate_checks, run_passed, stat
from .files import default_results_dir, prepare_output_dir, read_csv, strict, write_csv, write_envelope, write_json

__all__ = ["STATS", "default_results_dir", "evaluate_checks", "prepare_output_dir", "run_passed",
           "read_csv", "stat", "strict", "write_csv", "write_envelope", "write_json"]
