"""Persistence: typed SQLAlchemy models, engine and session, persistence functions."""
