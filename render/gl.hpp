// OpenGL 3.3 core entry points, linked from GLVND's libOpenGL (no loader needed: it
// dispatches to whichever context, EGL or GLX, is current).
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
