"""Reference implementations solero is checked against (never used by solero's own estimators).

Each module wraps an established library on the same inputs as a solero estimator, so that tests,
experiments and benchmarks can put the two side by side; import the module you need:

- :mod:`solero.reference.filterpy_ekf`: the rover filter's model as a covariance-form EKF on
  filterpy's ``ExtendedKalmanFilter`` (the check of :mod:`solero.fusion`).
- :mod:`solero.reference.opencv_vme`: stereo visual odometry with OpenCV (ORB, row-constrained
  stereo matching, ``solvePnPRansac``), the check of :mod:`solero.vision`.

They are slow and simple on purpose; solero's own algorithms live in the Rust core.
"""
