#pragma once
// OpenGL 4.3 core entry points: libGL (GLVND) exports every core function, so the viewer links
// it directly instead of carrying a loader.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
