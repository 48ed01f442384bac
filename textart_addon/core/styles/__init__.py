"""Drawing styles: each turns a :class:`~textart_addon.core.scene.Scene` into a
:class:`~textart_addon.core.drawing.Drawing` (``text`` — paper 000, ``hatch`` — paper 001,
``boundary``, and the ``outline`` overlay)."""
