"""What a run leaves: its metrics (:mod:`.metrics`), its checks (:mod:`.checks`) and its files
(:mod:`.files`)."""

from .checks import evaluate_checks, run_passed
from .files import default_results_dir, prepare_output_dir, strict, write_csv, write_json
from .metrics import metric_signals, metrics, signals, stat, torque_bound

__all__ = ["default_results_dir", "evaluate_checks", "metric_signals", "metrics",
           "prepare_output_dir", "run_passed", "signals", "stat", "strict", "torque_bound",
           "write_csv", "write_json"]
