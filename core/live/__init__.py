"""The live dive: transports that bring pings and navigation from a vehicle, the recorder that appends them
to the session as they arrive, and the bounded workers every live method runs on (newest kept, drops
counted). Nothing here imports Qt: the window and the CLI drive the same objects."""
