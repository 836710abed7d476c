"""The shipped scenario files (the paper's experiments and ours): ``flexrobot scenarios`` lists
them, ``flexrobot run NAME`` runs one from any directory."""
