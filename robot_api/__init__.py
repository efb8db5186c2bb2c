"""The neutral layer between the robot side and the simulator: the ``Robot`` and ``Arm``
protocols (``protocol``), the stamped messages and detection types (``messages``) and plane
geometry (``geometry``). It imports nothing of ours (numpy and the standard library only), so
that perception, navigation, behaviours and the simulator all depend on it and not on each other.
"""
