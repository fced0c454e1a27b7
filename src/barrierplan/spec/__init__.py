"""spec stage (see DESIGN.md)."""
