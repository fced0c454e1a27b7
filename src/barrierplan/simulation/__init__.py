"""simulation stage (see DESIGN.md)."""
