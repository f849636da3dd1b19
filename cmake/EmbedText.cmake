# Script mode: writes OUT, a C++ file defining `const char* const SYMBOL` with the text of IN.
file(READ ${IN} content)
set(delim "skyforge_embed")
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\nnamespace skyforge::embedded {\nextern const char* const ${SYMBOL};\nconst char* const ${SYMBOL} = R\"${delim}(${content})${delim}\";\n}\n")
