"""The study: its case matrix, the runner of `taichi-dem reproduce`, its figures and report."""
