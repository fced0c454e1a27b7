"""abstraction stage (see DESIGN.md)."""
