"""Parameter studies whose tables and figures the README quotes (python -m studies.<name>)."""
