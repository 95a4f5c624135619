"""Task plug-ins: one folder a task (scenario or instance, env, expert, FOP structure)."""
