"""heronav.predict (see DESIGN in docs/architecture.md)."""
