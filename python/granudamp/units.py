"""The SI units of every estimate an analysis reports, as written to the ``units``
attributes of the result and sweep files and printed beside the estimates.

An energy per excitation cycle (``W_f``, ``E_d`` and its parts, ``input_per_cycle``,
their errors) is in :data:`ENERGY_PER_CYCLE`, ``J/cycle``, wherever it is printed or
stored; an energy that is not per cycle (the ledger's) is in ``J``."""
from __future__ import annotations

__all__ = ["ANALYSIS_UNITS", "ENERGY_PER_CYCLE", "estimate_units"]

#: the unit of an energy per excitation cycle: the energy, in J, over one cycle
ENERGY_PER_CYCLE = "J/cycle"
_J = ENERGY_PER_CYCLE

#: estimate name: its unit
ANALYSIS_UNITS = {"m_eq": "kg", "m_rel": "kg", "xi": "-", "C_eq": "N s/m", "W_f": _J,
                  "X": "m", "A_m": "m/s^2", "omega": "rad/s", "total_mass": "kg",
                  "cycles_used": "-", "drift": "-", "xi_energy": "-", "rotational_share": "-",
                  "theta": "rad", "mass": "kg", "stiffness": "N/m", "drift_error": "-",
                  "fluctuation": "-", "m_eq_error": "kg", "m_rel_error": "kg", "xi_error": "-",
                  "C_eq_error": "N s/m", "W_f_error": _J, "X_error": "m",
                  "xi_energy_error": "-", "transient_cycles": "-", "correlation_cycles": "cycles",
                  "m_eff": "kg", "m_eff_error": "kg", "m_eff_ratio": "-",
                  "m_eff_ratio_error": "-", "c_eff": "N s/m", "c_eff_error": "N s/m",
                  "E_d": _J, "E_d_error": _J, "E_d_force": _J, "E_d_force_error": _J,
                  "E_d_normalized": "-", "E_d_normalized_error": "-", "X_c": "m",
                  "A_c": "m/s^2", "input_per_cycle": _J,
                  # replicas: the within-run part of an error and the between-run scatter
                  "xi_within_error": "-", "xi_between_sd": "-", "m_eq_within_error": "kg",
                  "m_eq_between_sd": "kg", "E_d_force_within_error": _J,
                  "E_d_force_between_sd": _J, "m_eff_within_error": "kg",
                  "m_eff_between_sd": "kg",
                  # a frequency step of a frequency response
                  "frequency": "Hz", "X_transient": "m"}


def estimate_units(name: str) -> str:
    """The unit of the estimate `name`.

    Parameters
    ----------
    name : str
        An estimate's name (an :data:`ANALYSIS_UNITS` key, or ``E_d_<mechanism>``).

    Returns
    -------
    str
        Its unit: :data:`ENERGY_PER_CYCLE` for a part of ``E_d``, "-" for a
        dimensionless or unknown estimate.
    """
    if name in ANALYSIS_UNITS:
        return ANALYSIS_UNITS[name]
    return ENERGY_PER_CYCLE if name.startswith("E_d") else "-"
