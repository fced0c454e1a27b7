"""barriers stage (see DESIGN.md)."""
