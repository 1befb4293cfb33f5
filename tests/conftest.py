"""Shared test setup.

Determinism (issue 23): importing the package first pins the numerical libraries' CPU code paths
before any test module loads numpy or torch (fullbody_grasp/determinism.py)."""
import fullbody_grasp  # noqa: F401  (first: sets OPENBLAS_CORETYPE, MKL_CBWR, ... before numpy/torch load)
