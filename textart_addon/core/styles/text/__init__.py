"""Half-toned text (paper 000): fonts, layout (Eqs. 4.1-4.2), composition, shading."""
