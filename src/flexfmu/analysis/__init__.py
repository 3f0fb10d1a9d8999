"""Analysis of results: flight numbers, the thesis-style plots (chapters 5, 6) and co-simulated
bench and flight records."""
