"""berteam: Marine Capture-the-Flag (Pyquaticus 847b, in Rust) as PettingZoo and vectorised
environments, its fixed-policy agents, and the BERTeam and MCAA team selectors.

>>> from berteam import parallel_env
>>> env = parallel_env()
>>> observations, infos = env.reset(seed=0)
"""

from berteam._core import NUM_ACTIONS
from berteam.agents import FixedAgent, FIXED_AGENTS
from berteam.env import MarineCTF, parallel_env
from berteam.selectors import BERTeam, MCAA
from berteam.vector import VectorEnv

__all__ = [
    "NUM_ACTIONS",
    "FixedAgent",
    "FIXED_AGENTS",
    "MarineCTF",
    "parallel_env",
    "VectorEnv",
    "BERTeam",
    "MCAA",
]
__version__ = "0.1.0"
