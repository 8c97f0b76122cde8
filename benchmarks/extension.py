"""Loading another build's kernel: the code a benchmark's child process runs first, so
that `import granudamp` finds that build's extension instead of the installed one.

`LOAD_BUILD` is Python source for `python -c`: with sys.argv[1] a directory that holds a
`_kernel.cpython-*.so` (a meson build directory, or an installed package's folder), that
extension becomes `granudamp._kernel`; with sys.argv[1] empty, the installed one stays.
"""

LOAD_BUILD = r'''
import sys, importlib.util, importlib.machinery, pathlib
if sys.argv[1]:
    _path = next(pathlib.Path(sys.argv[1]).glob("_kernel.cpython-*.so"))
    _loader = importlib.machinery.ExtensionFileLoader("granudamp._kernel", str(_path))
    _spec = importlib.util.spec_from_file_location("granudamp._kernel", _path, loader=_loader)
    _mod = importlib.util.module_from_spec(_spec)
    _loader.exec_module(_mod)
    sys.modules["granudamp._kernel"] = _mod
'''
