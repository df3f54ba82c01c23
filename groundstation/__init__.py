"""The laptop side: links, control, estimation, missions, TUI, command line."""
