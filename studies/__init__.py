"""Study scripts driven by ``colf-mb study NAME``; each writes a results folder (CSV, Markdown
table, PNG figures, the configuration, code version and device) and returns a one-line summary."""
