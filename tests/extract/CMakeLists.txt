mxr_add_test(test_extract
  test_colour.cpp
  test_foreground.cpp
  test_shadow.cpp
  test_mask_metrics.cpp
  test_bgsub_data.cpp
  LIBS mxr_extract mxr_morph mxr_eval
)
