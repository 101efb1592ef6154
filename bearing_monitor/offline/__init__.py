"""Offline analysis of files and bags, shared by the CLI, the scripts and the tests."""
