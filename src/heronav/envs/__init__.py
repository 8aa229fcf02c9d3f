"""heronav.envs (see DESIGN in docs/architecture.md)."""
