"""systems stage (see DESIGN.md)."""
