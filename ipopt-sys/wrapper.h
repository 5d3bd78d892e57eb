#include <coin/IpStdCInterface.h>
