"""Control, pure and without I/O: the sine and random controllers, safety, response limiting, the
shaker model and drive synthesis."""
