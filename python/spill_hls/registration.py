"""Registers `spill_hls/Spill-v0` with Gymnasium by name only, so `import spill_hls` stays light."""

ENV_ID = "spill_hls/Spill-v0"


def register() -> None:
    """Register the env (and its vector form) with Gymnasium, once; a no-op without gymnasium."""
    try:
        import gymnasium
    except ImportError:  # gymnasium is a dependency; tolerate its absence in minimal installs
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="spill_hls.envs.spill_env:SpillEnv",
            vector_entry_point="spill_hls.envs.vector_env:SpillVectorEnv",
            max_episode_steps=None,
        )
