"""Everything written to disk: controller files, reports, plots (the only matplotlib user)."""
