"""What users look at: the result figures in the style of the paper (:mod:`.plots`:
``plot_results``), the robot moving (:mod:`.animate`: ``write_animation``,
``robot_shape``; drawn by :mod:`.draw`) and the self-contained report pages of a run and of a
sweep (:mod:`.report`: ``write_report``, ``write_sweep_report``).

Every picture is drawn headless (matplotlib's Agg canvas, never pyplot); matplotlib is imported
only in this package, and only when a picture is drawn.
"""
