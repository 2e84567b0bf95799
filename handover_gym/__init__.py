"""handover_gym: a benchmark for robot-to-human object handover with tactile sensing.

A simulated Shadow Dexterous Hand with BioTac fingertips (MuJoCo) holds an object under the
effort controller of Gómez Eguíluz et al., IROS 2017, while a person perturbs or pulls it.
"""

__version__ = "0.1.0"

from gymnasium.envs.registration import register

register(id="handover_gym/ShadowHandover-v0", entry_point="handover_gym.env:ShadowHandoverEnv")
