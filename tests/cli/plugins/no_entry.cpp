// A shared library that is no mxr plugin: it exports neither plugin function.
extern "C" int mxr_test_not_a_plugin() { return 1; }
