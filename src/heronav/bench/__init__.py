"""heronav.bench (see DESIGN in docs/architecture.md)."""
