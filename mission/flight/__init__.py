"""The flight recorder: every tick of a mission in an MCAP file (``flight.mcap``) that opens in
Foxglove, and the commands that read it back (``mission replay``, ``mission diff``, ``mission why``).

- ``schemas``: the channels' JSON schemas (Foxglove's well-known ones where they fit);
- ``recorder``: ``FlightRecorder``, fed by the run loop after every tick;
- ``reading``: a recording read back into ticks, blackboard writes and events.
"""
