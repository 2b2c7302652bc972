"""Thesis studies (iajr-study)."""
