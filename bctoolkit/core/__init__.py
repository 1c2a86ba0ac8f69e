"""Core types: planar poses, beliefs, observations, actions, plugin registry, config."""
