# Segment module shaders (paint selection, SPEC §6), embedded with the rest.
list(APPEND FLUOCAST_SHADER_FILES
  segment/brick_common.glsl
  segment/brush_seed.comp.glsl
  segment/diffuse.comp.glsl
  segment/erase_combine.comp.glsl
  segment/select_bricks.comp.glsl
)
