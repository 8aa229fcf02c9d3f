"""heronav.policies (see DESIGN in docs/architecture.md)."""
