# The web page in a real browser: tests/browser/test_browser.py (Python 3 standard library)
# drives Debian's headless chromium through chromedriver (W3C WebDriver) against a daemon it
# starts itself. Label "browser" (not run by the sanitizer builds). The screenshot is saved
# here, in the build tree: web.png (and web-error.png, web-failure.png on a failure).
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(WARNING "python3 not found: the browser test is not registered "
                  "(scripts/install-deps.sh with WITH_BROWSER=1 installs it)")
  return()
endif()
add_test(NAME browser_web
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_browser.py
          --bin $<TARGET_FILE:drivetrain> --out ${CMAKE_CURRENT_BINARY_DIR})
# PROCESSORS 2: chromium and the daemon want the whole (2-core) machine for a steady run.
set_tests_properties(browser_web PROPERTIES LABELS browser TIMEOUT 300 PROCESSORS 2)
