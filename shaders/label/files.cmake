# Label module shaders (Synthetic Brainbow, connected components; SPEC §7), embedded with the rest.
list(APPEND FLUOCAST_SHADER_FILES
  label/common.glsl
  label/init_ids.comp.glsl
  label/gradient.comp.glsl
  label/measure.comp.glsl
  label/count.comp.glsl
  label/merge.comp.glsl
  label/mark.comp.glsl
)
