"""The software that runs on each vehicle. Never imports Django."""
