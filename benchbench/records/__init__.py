"""Run records: the typed record of one run, its JSON files, and every record as one table."""
