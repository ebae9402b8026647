// A plugin that needs a function no library provides (as one built against a newer mxr
// would): dlopen with RTLD_NOW refuses it, and dlerror names the symbol.
#include "runtime/plugin.hpp"

extern "C" void mxr_test_no_such_function();

MXR_PLUGIN(registry) {
  (void)registry;
  mxr_test_no_such_function();
}
