"""DP environments: configuration, the shared compiled kernel, single and native vector envs."""

from dp_gym.envs.config import DPEnvConfig
from dp_gym.envs.dp_env import DPEnv
from dp_gym.envs.registration import ENV_SPECS, register_envs
from dp_gym.envs.vector import DPVectorEnv

__all__ = ["ENV_SPECS", "DPEnv", "DPEnvConfig", "DPVectorEnv", "register_envs"]
