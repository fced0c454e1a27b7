"""discrete stage (see DESIGN.md)."""
