mxr_add_test(test_extract
  test_colour.cpp
  test_foreground.cpp
  test_shadow.cpp
  test_morph.cpp
  test_mask_ops.cpp
  test_mask_metrics.cpp
  test_bgsub_data.cpp
  LIBS mxr_extract mxr_eval
)
