# Replaced by the render work: embeds shaders/*.glsl into a generated C++ table.
