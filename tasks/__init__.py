"""Task plug-ins: one folder a task (scenario or instance, env, expert, FOP structure).

Importing the package registers every task's env under a gymnasium id (:mod:`tasks.gym`).
"""

from tasks.gym import register_envs

register_envs()
