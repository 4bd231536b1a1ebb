"""The live link to the rack's PLC over ADS (TwinCAT): PLC maps, push, record, and the twin as a virtual PLC.

- :mod:`.plcmap`: ``experiments/plc/NAME.yaml``, our keys beside the PLC's symbols and IEC types, validated;
- :mod:`.ads`: the client side (pyads, imported only when a connection opens: the ``plc`` extra);
- :mod:`.push`: a configuration's values onto the PLC, refused before anything is written, restored on failure;
- :mod:`.record`: the PLC's sample ring read in blocks into a raw log;
- :mod:`.twin`: the twin behind an ADS server (pyads' test server), for tests and for trying a lab's scripts.

docs/plc.md describes the map, the PLC-side buffer layout and the commands.
"""

from .plcmap import IEC_TYPES, PlcMap, load_map, map_names

__all__ = ["IEC_TYPES", "PlcMap", "load_map", "map_names"]
