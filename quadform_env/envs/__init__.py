"""Environment adapters over the batched formation task."""

from quadform_env.task.config import OPTIONS, build_scenario, build_task, training_scenario

from .parallel import FormationParallelEnv, agent_names

__all__ = ["OPTIONS", "FormationParallelEnv", "agent_names", "build_scenario", "build_task", "training_scenario"]
