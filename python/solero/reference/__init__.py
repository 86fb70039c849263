"""Reference implementations solero is checked against (never used by solero's own estimators).

Each module wraps an established library on the same inputs as a solero estimator, so that tests,
experiments and benchmarks can put the two side by side; import the module you need, e.g.
``from solero.reference import opencv_vme``.
"""
