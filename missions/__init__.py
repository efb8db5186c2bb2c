"""Mission files (BehaviorTree.CPP v4 XML): ``matchmaker.xml`` and any others; installed with the
package as its data, so that ``mission run --mission NAME`` finds ``NAME.xml`` here however the
project was installed (``mission.tree.MISSIONS``)."""
