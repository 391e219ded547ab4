"""The server side of the agent protocol (docs/report_path.md)."""
