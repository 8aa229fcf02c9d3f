"""heronav.layouts (see DESIGN in docs/architecture.md)."""
