# rotorbench_ui: the interactive workbench (Dear ImGui 1.86 + GLFW + OpenGL 3.3 core).
# Built only when the GUI packages are present; core and the headless tools never need them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET GLOBAL imgui)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET GLOBAL stb)
find_package(glfw3 3.3 REQUIRED)
find_package(OpenGL REQUIRED)

set(ROTORBENCH_UI_SOURCES gl_lines.cpp plot.cpp plot_draw.cpp plot_xy.cpp view3d.cpp platform.cpp workbench.cpp
    identify_session.cpp diagnosis_session.cpp app.cpp panel_vehicle.cpp panel_inputs.cpp
    panel_maneuvers.cpp panel_plots.cpp panel_view.cpp panel_identify.cpp panel_diagnosis.cpp)
add_library(rotorbench_ui STATIC ${ROTORBENCH_UI_SOURCES})
target_include_directories(rotorbench_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rotorbench_ui PUBLIC rotorbench_diagnose rotorbench_identify rotorbench_sim PkgConfig::IMGUI PkgConfig::STB glfw OpenGL::GL ${CMAKE_DL_LIBS})
# The system font used when assets/fonts/ui.ttf is absent (assets/fonts/README.md): DejaVu Sans
# from Debian's fonts-dejavu-core, found here rather than spelled out in the code.
find_file(ROTORBENCH_UI_FONT NAMES DejaVuSans.ttf
          PATHS /usr/share/fonts/truetype/dejavu /usr/share/fonts/TTF /usr/share/fonts/dejavu NO_DEFAULT_PATH
          DOC "TrueType font of the workbench when assets/fonts/ui.ttf is absent")
if(NOT ROTORBENCH_UI_FONT)
  message(STATUS "DejaVuSans.ttf not found (apt-get install fonts-dejavu-core): the workbench uses Dear ImGui's built-in font")
  set(ROTORBENCH_UI_FONT_PATH "")
else()
  set(ROTORBENCH_UI_FONT_PATH "${ROTORBENCH_UI_FONT}")
endif()
target_compile_definitions(rotorbench_ui PRIVATE ROTORBENCH_ASSETS="${PROJECT_SOURCE_DIR}/assets"
  ROTORBENCH_UI_FONT="${ROTORBENCH_UI_FONT_PATH}"
  ROTORBENCH_DATA_DIR="${ROTORBENCH_DATA_DIR}")
