"""Tables, figures and run diagnostics."""
