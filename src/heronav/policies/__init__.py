"""Navigation policies (paper section 6.1): the classical baselines ORCA* and geodesic
waypoints + ORCA, and the shared action set. Value networks live elsewhere."""

from heronav.policies.orca_star import GeodesicOrca, OrcaStar, make_policy
from heronav.sim.actions import N_ACTIONS, action_table, speeds

__all__ = ["N_ACTIONS", "GeodesicOrca", "OrcaStar", "action_table", "make_policy", "speeds"]
