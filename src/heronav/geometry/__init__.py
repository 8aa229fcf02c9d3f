"""heronav.geometry (see DESIGN in docs/architecture.md)."""
