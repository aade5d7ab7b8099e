"""The bus binding of the SRC: process modules as module requests and actions, bus keys as fluents."""
