"""Analysis of results: flight numbers and plots (thesis chapter 6)."""
