// The one translation unit that compiles Boost.JSON's implementation for the io library (the
// Debian package ships it header-only: no libboost_json to link). Other files include
// <boost/json.hpp> only.
#include <boost/json/src.hpp>
