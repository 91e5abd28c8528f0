"""Helpers shared by the tests."""

import copy
from importlib import resources

import numpy as np
import yaml


def random_configurations(robot, n, seed):
    """Seeded uniform joint positions within the limits, array (n, 6)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(n, 6))


def default_description_mapping():
    """A fresh, mutable copy of the built-in powercube6 description as parsed YAML."""
    text = (resources.files("throwplan.robot") / "data" / "powercube6.yaml").read_text()
    return copy.deepcopy(yaml.safe_load(text))
