"""Helpers the scenario scripts share: where the specs are, fits of decays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def default_spec(name: str = "pinch_grasp.itasc", folder: str = "specs") -> Path:
    """``folder/name`` relative to the working directory if it exists there, else in the
    checkout this file belongs to."""
    here = Path(folder) / name
    if here.is_file():
        return here
    return ROOT / folder / name


def fit_rate(t: np.ndarray, err: np.ndarray) -> tuple[float, float]:
    """Least-squares fit of log |err| = a - rate t; returns (rate 1/s, max |log-residual|).

    t: (n,) s; err: (n,) the decaying quantity (its zeros are left out)."""
    m = np.abs(err) > 0
    t, le = t[m], np.log(np.abs(err[m]))
    A = np.vstack([np.ones_like(t), -t]).T
    (a, rate), *_ = np.linalg.lstsq(A, le, rcond=None)
    return float(rate), float(np.max(np.abs(A @ [a, rate] - le)))
