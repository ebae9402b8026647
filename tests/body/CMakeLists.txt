mxr_add_test(test_body
  test_bounding.cpp
  test_sphere.cpp
  LIBS mxr_body
)
