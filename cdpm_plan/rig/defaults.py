"""The executor's timing defaults, chosen by measurement (docs/performance.md, "Buffer and watchdog defaults").

Kept free of imports so that the CLI can show them in ``cdpm execute --help`` without loading the rig.
"""
BUFFER_S = 0.5        # s of setpoints kept ahead in every PLC's ring (StreamOptions.lookahead_s)
WATCHDOG_MS = 500     # ms: the PLCs hold when the PC's heartbeat stops this long; the PC waits as long on a PLC
