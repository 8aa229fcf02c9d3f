"""heronav.sim (see DESIGN in docs/architecture.md)."""
