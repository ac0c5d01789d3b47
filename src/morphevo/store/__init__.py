"""The database: SQLAlchemy 2 ORM schema and the few queries the rest needs."""
