"""Coefficient sets of the CA50 model (Eqn 22) and their ROS parameter-file form.

The coefficients assume pressure in **bar**, temperature in K, speed in rpm, EGR and X_r as
fractions 0-1 and angles in CAD. ``c7`` of Eqn 9 is folded into ``c11`` (Eqn 16), so a set holds
``c1 ... c6, c8 ... c11, k_c`` and ``x_r_mean`` (the mean residual fraction used by the
feedforward law, Eqn 71).

A parameter file is a ROS 2 parameter file (``ros2 run ... --params-file``)::

    /**:
      ros__parameters:
        c1: 1.0504e-04
        ...
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

COEFFICIENT_NAMES = ("c1", "c2", "c3", "c4", "c5", "c6", "c8", "c9", "c10", "c11", "k_c")
"""Fitted coefficients of Eqn 22, in the order used for vectors (calibration)."""


@dataclass(frozen=True)
class ModelCoefficients:
    """One coefficient set of the CA50 model, Eqn 22; the defaults are the paper's Table 3.

    Units follow the model's inputs: pressure in bar, temperature in K, speed in rpm, EGR and
    X_r as fractions 0-1, angles in CAD.

    Parameters
    ----------
    c1, c2 : float
        EGR dependence of the ignition-delay prefactor (c1 EGR + c2), Eqns 4 and 21.
    c3, c4 : float
        Exponents of phi_NG and phi_DI in the ignition delay, Eqns 4 and 21.
    c5, c6 : float
        Arrhenius exponent c5 P^c6 / T (c5 in K bar^-c6), Eqns 4 and 21.
    c8 : float
        Dilution exponent of the burn duration, Eqn 9.
    c9, c10 : float
        Exponents of phi_NG and phi_DI in the burn duration, Eqn 9.
    c11 : float
        Burn term (ln 2 / a)^(1/b) c7, CAD, Eqn 16.
    k_c : float
        Polytropic exponent of Eqns 19-20, > 1.
    x_r_mean : float
        Mean residual fraction used by the feedforward law in place of X_r, in [0, 1)
        (the paper: 0.0329, Eqn 71).

    Raises
    ------
    ValueError
        If a value is not a finite number, ``k_c <= 1`` or ``x_r_mean`` is outside [0, 1).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 16, 19-22 and 71, Table 3.

    Examples
    --------
    >>> ModelCoefficients().c5
    9591.9
    """

    c1: float = 1.0504e-4
    c2: float = 1.4958e-4
    c3: float = 0.2284
    c4: float = -0.2604
    c5: float = 9591.9
    c6: float = -0.5962
    c8: float = 0.8292
    c9: float = 0.0522
    c10: float = -0.9682
    c11: float = 1.3359
    k_c: float = 1.0546
    x_r_mean: float = 0.0329

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"model coefficient {f.name}={v!r} must be a finite number")
        if self.k_c <= 1.0:
            raise ValueError(
                f"model coefficient k_c={self.k_c!r} must be > 1 (polytropic exponent)")
        if not 0.0 <= self.x_r_mean < 1.0:
            raise ValueError(f"model coefficient x_r_mean={self.x_r_mean!r} must be in [0, 1)")

    def as_vector(self) -> list[float]:
        """Return the fitted coefficients in :data:`COEFFICIENT_NAMES` order.

        Returns
        -------
        list of float
        """
        return [getattr(self, n) for n in COEFFICIENT_NAMES]

    def with_vector(self, vector) -> "ModelCoefficients":
        """Return a copy with the fitted coefficients replaced.

        Parameters
        ----------
        vector : sequence of float
            The 11 fitted coefficients in :data:`COEFFICIENT_NAMES` order.

        Returns
        -------
        ModelCoefficients
        """
        values = {n: float(v) for n, v in zip(COEFFICIENT_NAMES, vector)}
        return dataclasses.replace(self, **values)

    def as_dict(self) -> dict[str, float]:
        """Return every field (fitted coefficients and ``x_r_mean``) by name.

        Returns
        -------
        dict of str to float
        """
        return dataclasses.asdict(self)


PAPER_TABLE3 = ModelCoefficients()
"""The paper's Table 3."""

PARAMETER_NAMES = tuple(f.name for f in dataclasses.fields(ModelCoefficients))


def coefficients_from_mapping(values: dict, source: str = "parameters") -> ModelCoefficients:
    """Build a set from a mapping holding every name in :data:`PARAMETER_NAMES`.

    Extra keys are ignored (a node's parameter file holds other parameters too).

    Parameters
    ----------
    values : dict
        Mapping of coefficient name to number.
    source : str, optional
        What ``values`` came from, for error messages (a file name, "parameters").

    Returns
    -------
    ModelCoefficients

    Raises
    ------
    ValueError
        Naming ``source``, if a name is missing or a value is not a valid number.
    """
    missing = [n for n in PARAMETER_NAMES if n not in values]
    if missing:
        raise ValueError(f"{source}: missing model coefficient(s) {', '.join(missing)}")
    kwargs = {}
    for n in PARAMETER_NAMES:
        v = values[n]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{source}: model coefficient {n}={v!r} must be a number")
        kwargs[n] = float(v)
    try:
        return ModelCoefficients(**kwargs)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None


def load_coefficients(path) -> ModelCoefficients:
    """Read a coefficient set from a ROS 2 parameter file (``/**: ros__parameters: ...``).

    Parameters
    ----------
    path : str or os.PathLike
        The parameter file; the first node section with ``ros__parameters`` is used.

    Returns
    -------
    ModelCoefficients

    Raises
    ------
    ValueError
        Naming the file, if it cannot be read, is not a parameter file or lacks a coefficient.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: cannot read parameter file: {exc}") from None
    if not isinstance(doc, dict) or not doc:
        raise ValueError(f"{path}: not a ROS parameter file (expected '<node>: ros__parameters:')")
    for node_name, section in doc.items():
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            return coefficients_from_mapping(section["ros__parameters"], f"{path} [{node_name}]")
    raise ValueError(f"{path}: no 'ros__parameters' section found")


def save_coefficients(coeffs: ModelCoefficients, path, comment: str = "") -> Path:
    """Write ``coeffs`` as a ROS 2 parameter file that applies to every node (``/**``).

    Parameters
    ----------
    coeffs : ModelCoefficients
        The set to write (7 significant digits).
    path : str or os.PathLike
        Output file; parent directories are created.
    comment : str, optional
        Text written as ``#`` comment lines at the top.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = []
    for line in comment.strip().splitlines():
        lines.append(f"# {line}".rstrip())
    lines += ["/**:", "  ros__parameters:"]
    for n in PARAMETER_NAMES:
        lines.append(f"    {n}: {getattr(coeffs, n):.6e}")
    path.write_text("\n".join(lines) + "\n")
    return path
