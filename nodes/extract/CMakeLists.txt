add_library(mxr_extract STATIC
  colour.cpp
  foreground.cpp
  register.cpp
  shadow.cpp
)
target_link_libraries(mxr_extract PUBLIC mxr_types opencv_video)
