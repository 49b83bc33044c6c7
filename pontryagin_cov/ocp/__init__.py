"""One slice: its problem, necessary conditions and solvers (never imports `coverage`)."""
