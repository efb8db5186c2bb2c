"""The story domain: the node library of the matchmaker (and the BT.CPP control nodes), the tree files."""
