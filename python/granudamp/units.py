"""The SI units of every estimate an analysis reports, as written to the ``units``
attributes of the result and sweep files."""
from __future__ import annotations

__all__ = ["ANALYSIS_UNITS", "estimate_units"]

#: estimate name: its unit
ANALYSIS_UNITS = {"m_eq": "kg", "m_rel": "kg", "xi": "-", "C_eq": "N s/m", "W_f": "J",
                  "X": "m", "A_m": "m/s^2", "omega": "rad/s", "total_mass": "kg",
                  "cycles_used": "-", "drift": "-", "xi_energy": "-", "rotational_share": "-",
                  "theta": "rad", "mass": "kg", "stiffness": "N/m", "drift_error": "-",
                  "fluctuation": "-", "m_eq_error": "kg", "m_rel_error": "kg", "xi_error": "-",
                  "C_eq_error": "N s/m", "W_f_error": "J", "X_error": "m",
                  "xi_energy_error": "-", "transient_cycles": "-", "correlation_cycles": "cycles",
                  "m_eff": "kg", "m_eff_error": "kg", "m_eff_ratio": "-",
                  "m_eff_ratio_error": "-", "c_eff": "N s/m", "c_eff_error": "N s/m",
                  "E_d": "J", "E_d_error": "J", "E_d_force": "J", "E_d_force_error": "J",
                  "E_d_normalized": "-", "E_d_normalized_error": "-", "X_c": "m",
                  "A_c": "m/s^2", "input_per_cycle": "J",
                  # replicas: the within-run part of an error and the between-run scatter
                  "xi_within_error": "-", "xi_between_sd": "-", "m_eq_within_error": "kg",
                  "m_eq_between_sd": "kg", "E_d_force_within_error": "J",
                  "E_d_force_between_sd": "J", "m_eff_within_error": "kg",
                  "m_eff_between_sd": "kg"}


def estimate_units(name: str) -> str:
    """The unit of the estimate `name` ("-" for a dimensionless or unknown one)."""
    if name in ANALYSIS_UNITS:
        return ANALYSIS_UNITS[name]
    return "J" if name.startswith("E_d") else "-"
