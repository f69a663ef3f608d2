from .h5md import H5MDWriter, read_checkpoint, read_h5md, write_checkpoint  # noqa: F401
