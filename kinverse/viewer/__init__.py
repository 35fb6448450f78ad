"""An interactive viewer in the browser (viser): see a robot, drag a target, watch the loop follow.

Needs the ``viewer`` extra (``pip install 'kinverse[viewer]'``: viser and trimesh); this
package imports them only when a viewer starts. ``docs/viewer.md`` describes the use and
the architecture:

- :mod:`~kinverse.viewer.meshes`: the visuals a URDF names and where their files are;
- :mod:`~kinverse.viewer.frames`, :mod:`~kinverse.viewer.tree_frames`: world poses of every link
  from forward kinematics (a chain, a whole tree);
- :mod:`~kinverse.viewer.mjcf_visuals`: the geoms of an MJCF model, as MuJoCo compiled them;
- :mod:`~kinverse.viewer.plant`: what the loop drives (a chain to one target, a tree to many);
- :mod:`~kinverse.viewer.scene`: the robot in the viser scene (meshes or capsules);
- :mod:`~kinverse.viewer.follow`: the closed loop following the target, in its own thread;
- :mod:`~kinverse.viewer.controls`: the panel;
- :mod:`~kinverse.viewer.overlay`: a reachability map drawn over the scene;
- :mod:`~kinverse.viewer.session`: the server's lifecycle shared by every session;
- :mod:`~kinverse.viewer.server`: :func:`serve` and the :class:`Viewer` handle;
- :mod:`~kinverse.viewer.replay`: replays of ``kinverse track`` and ``kinverse paper``
  folders, and reachability-map overlays.
"""

from kinverse.viewer.follow import LoopSettings
from kinverse.viewer.replay import Replay, replay
from kinverse.viewer.server import Viewer, serve

__all__ = ["LoopSettings", "Replay", "Viewer", "replay", "serve"]
