#pragma once
// The one place that includes the GL headers: core-profile declarations only (no legacy GL), with
// prototypes resolved by linking libOpenGL from glvnd.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
