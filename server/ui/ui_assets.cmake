# The dashboard's files (server/ui/), built into the daemon: at build time embed_assets.cmake
# writes them into one generated .cpp as byte arrays, so the daemon serves the page with no
# file beside it and no network. The list is explicit: a file is served only when named here.
set(SINDYRL_UI_DIR ${CMAKE_CURRENT_LIST_DIR})
set(SINDYRL_UI_FILES
  index.html
  app.css
  app.mjs
  api.mjs
  sse.mjs
  format.mjs
  plots.mjs
  favicon.svg
  vendor/uplot/uPlot.iife.min.js
  vendor/uplot/uPlot.min.css)

# Adds the generated source to `target` (a library holding server/ui/ui_assets.cpp).
function(sindyrl_add_ui_assets target)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/ui_assets_data.cpp)
  set(deps)
  foreach(f ${SINDYRL_UI_FILES})
    list(APPEND deps ${SINDYRL_UI_DIR}/${f})
  endforeach()
  string(REPLACE ";" "|" files "${SINDYRL_UI_FILES}")
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DROOT=${SINDYRL_UI_DIR} -DFILES=${files} -DOUTPUT=${out}
            -P ${SINDYRL_UI_DIR}/embed_assets.cmake
    DEPENDS ${deps} ${SINDYRL_UI_DIR}/embed_assets.cmake
    COMMENT "Embedding the dashboard's files (server/ui) into the daemon"
    VERBATIM)
  target_sources(${target} PRIVATE ${out})
endfunction()
