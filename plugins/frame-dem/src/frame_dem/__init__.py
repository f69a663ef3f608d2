"""frame-dem: DEM powders for frame (thesis chapter 3).

- random packing generator (3.1): scene ``dem.packing``, :mod:`frame_dem.packing`
- extent of amorphous bodies (3.26, 3.32, volume analogue): :mod:`frame_dem.extent`
- die pressing with the Coube contact law: scene ``dem.pressing``, :mod:`frame_dem.pressing`
"""

__version__ = "0.1.0"
