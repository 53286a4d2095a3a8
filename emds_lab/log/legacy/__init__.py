"""The JSON run logs written before the Foxglove SDK: builders, schemas and writer.

Nothing in a run uses this package. It is kept so that the reader's support
for old logs is tested on logs made by the old code, and so that the
benchmarks can run the old path next to the new one in the same process.
"""
