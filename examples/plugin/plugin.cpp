// The plugin's one entry point: what graphrun calls after checking the ABI version.
#include "runtime/plugin.hpp"
#include "skin.hpp"

MXR_PLUGIN(registry) { registry.add<mxr_skin::SkinClassifier>(); }
