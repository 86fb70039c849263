"""Reference implementations solero is checked against (third-party libraries, written plainly).

- :mod:`solero.reference.filterpy_ekf`: the rover filter's model as a covariance-form EKF on
  filterpy's ``ExtendedKalmanFilter`` (the check of :mod:`solero.fusion`).

They are slow and simple on purpose; solero's own algorithms live in the Rust core.
"""
