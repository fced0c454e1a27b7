"""controllers stage (see DESIGN.md)."""
