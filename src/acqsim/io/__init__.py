"""Event records and their Parquet shards (schema, writing, reading, digests)."""
