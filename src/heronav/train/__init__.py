"""heronav.train (see DESIGN in docs/architecture.md)."""
