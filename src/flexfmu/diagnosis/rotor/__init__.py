"""Rotor records (thrust stands, thesis 5.3): static tables and step-response series."""
