"""XFRMLEARN (book chapter 5): structured reactive navigation plans learned from behaviour traces."""
