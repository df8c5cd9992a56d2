"""InterAct build toolkit: the library every stage calls."""
