"""The numba compilation flags the simulation core and the rack's own compiled calls share.

``FASTMATH``: the core (:func:`dualmotor_cli.sim.simulate_core`) is compiled with fastmath, without nnan/ninf
so that the divergence checks still see NaN and inf.  The mechanisms' own substep branches (motor friction,
rail variation, the gearbox) and the encoder noise are compiled as calls with the same flags rather than inlined
into the core: inlined, each branch multiplied the one core's size, and its first compile went from 28 s to
269 s.  A branch not taken costs nothing; one taken pays a call per substep.
"""

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
