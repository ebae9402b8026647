add_library(mxr_interact STATIC
  collision.cpp
  menu_hit.cpp
  register.cpp
)
target_link_libraries(mxr_interact PUBLIC mxr_types mxr_mask)
