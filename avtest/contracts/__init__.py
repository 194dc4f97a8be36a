"""Assume-guarantee contracts over LTL, test structures and campaigns, polyhedral contracts (Chapter 3)."""
