# granudamp: one Fortran kernel (static library) linked into the f2py extension
# granudamp._kernel and into the standalone solver granudamp-solve.
project('granudamp', ['c', 'fortran'],
  version: '0.1.0',
  license: 'MIT',
  meson_version: '>= 1.1.0',
  # b_lto: the force loop calls the contact laws of gd_contact for every contact; link-time
  # optimisation inlines them across modules (with -fno-semantic-interposition below, also
  # into the Python extension, whose position-independent code would keep every call):
  # 1.25x faster, the same numbers bit for bit
  default_options: ['buildtype=release', 'warning_level=1', 'fortran_std=f2018', 'c_std=c99',
                    'b_lto=true'],
)

fc = meson.get_compiler('fortran')
# -finline-limit: with GCC's default limits the link-time inliner still calls the friction
# law (tangential_force, project_history) at every contact; inlined, the force loop runs
# 1.21x faster, the same numbers bit for bit (benchmarks/bench_builds.py).  --param
# large-function-*: rhs holds the cylinders' and the spheres' contact loops; with GCC's
# default growth limits the inliner leaves the 2-D friction law called out of line again
# (the default 5 kg case's force evaluation: 82M instructions against 74M at baeca7d,
# callgrind); with these, 71M, the same numbers bit for bit.  --param inline-unit-growth:
# the kernel is one link-time unit, which GCC lets inlining grow by 40 % at most; at that
# bound the spheres' friction law (capped_spring_force_3d) stays a call at every sphere
# contact, and at 300 % it is inlined: the 1,000-sphere race bed's Verlet step takes 0.97
# times the instructions and runs in 0.88-0.94 times the time (docs/performance.md, "The
# build"), the extension grows from 0.9 to 1.7 MB, the same numbers bit for bit
kernel_args = fc.get_supported_arguments(['-O3', '-ffp-contract=off', '-fno-range-check',
                                          '-fno-semantic-interposition', '-finline-limit=2000',
                                          '--param=large-function-growth=400',
                                          '--param=large-function-insns=8000',
                                          '--param=inline-unit-growth=300'])
# -ffp-contract=off: no multiply and add fused into one rounding (an FMA), which -march=native
# would allow: whether GCC fuses one depends on what it has inlined around it, so the solver
# and the Python extension, inlined differently, would differ in the last bits, and a native
# build would round otherwise than a portable one.  Unfused, both builds and both front ends
# give the same numbers bit for bit (benchmarks/reference_runs.py, 21 of 21).
# -march=native with -Dcpu=native (meson.options): this machine's instruction set; the build
# records which (granudamp --version, gd_version.build_cpu)
# (not in a cross build, which compiles for another machine; nor where the compiler cannot
# keep multiply-adds unfused, whose numbers would then depend on the CPU).  The record names
# GCC's -march and the widest vectors it enabled: GCC may name an older CPU than this one
build_cpu = 'portable'
if get_option('cpu') == 'native'
  native_args = fc.get_supported_arguments(['-march=native'])
  if meson.is_cross_build()
    warning('cpu=native: a cross build compiles for another machine; built portable')
  elif not kernel_args.contains('-ffp-contract=off')
    warning('cpu=native: the compiler has no -ffp-contract=off; built portable')
  elif native_args.length() > 0
    kernel_args += native_args
    build_cpu = 'native'
    arch = ''
    enabled = []
    probe = run_command(fc.cmd_array() + ['-march=native', '-Q', '--help=target'], check: false)
    foreach line : probe.stdout().split('\n')
      words = line.strip().split()
      if words.length() == 2 and words[0] == '-march='
        arch = ', ' + words[1]
      elif words.length() == 2 and words[1] == '[enabled]'
        enabled += words[0]
      endif
    endforeach
    vectors = ''
    foreach isa : ['-mavx512f', '-mavx2', '-mavx', '-msse4.2']
      if vectors == '' and enabled.contains(isa)
        vectors = ', ' + isa.substring(2)
      endif
    endforeach
    build_cpu = 'native' + arch + vectors
  endif
endif

# OpenMP: run.threads shares a step's contact loops and long array passes between threads
# (core/gd_blocks.f90; gfortran's -fopenmp and libgomp, which come with the compiler)
omp_dep = dependency('openmp', language: 'fortran', required: false)
if not omp_dep.found()
  error('granudamp needs OpenMP for Fortran (gfortran brings it: libgomp). On ' +
        'Debian/Ubuntu: apt-get install gfortran (or run ./scripts/setup.sh)')
endif

py = import('python').find_installation(pure: false)
py_dep = py.dependency()

incdir_numpy = run_command(py, ['-c', 'import numpy; print(numpy.get_include())'],
  check: true).stdout().strip()
incdir_f2py = run_command(py, ['-c', 'import numpy.f2py; print(numpy.f2py.get_include())'],
  check: true).stdout().strip()
# as compile arguments, not include_directories(): a virtual environment inside the
# checkout (.venv) puts these headers in the source tree, where meson refuses absolute paths
np_dep = declare_dependency(compile_args: ['-I' + incdir_numpy, '-I' + incdir_f2py])

# ---- the kernel: physics only, no I/O library
kernel_lib = static_library('granudamp_kernel',
  # folders in the order they depend on each other (docs/developer.md)
  'fortran/core/gd_kinds.f90',
  'fortran/core/gd_errors.f90',
  'fortran/core/gd_machine.f90',
  'fortran/core/gd_random.f90',
  'fortran/core/gd_text.f90',
  'fortran/core/gd_namelist.f90',
  'fortran/core/gd_fields.f90',
  'fortran/core/gd_blocks.f90',
  'fortran/particles/gd_particles.f90',
  'fortran/contact/gd_geometry.f90',
  'fortran/contact/gd_materials.f90',
  'fortran/contact/normal/gd_hertz.f90',
  'fortran/contact/normal/gd_hooke.f90',
  'fortran/contact/normal/gd_normal.f90',
  'fortran/contact/damping/gd_viscous.f90',
  'fortran/contact/damping/gd_tsuji.f90',
  'fortran/contact/damping/gd_damping.f90',
  'fortran/contact/tangential/gd_coulomb.f90',
  'fortran/contact/tangential/gd_cundall.f90',
  'fortran/contact/tangential/gd_mindlin.f90',
  'fortran/contact/tangential/gd_tangential.f90',
  'fortran/contact/rolling/gd_rolling.f90',
  'fortran/contact/twisting/gd_twisting.f90',
  'fortran/contact/gd_contact.f90',
  'fortran/walls/gd_walls.f90',
  'fortran/walls/gd_container.f90',
  'fortran/state/gd_state.f90',
  'fortran/state/gd_stage.f90',
  'fortran/drive/gd_signal.f90',
  'fortran/drive/gd_primary.f90',
  'fortran/drive/gd_drive.f90',
  'fortran/neighbours/gd_neighbours.f90',
  'fortran/neighbours/gd_order.f90',
  'fortran/neighbours/gd_wall_list.f90',
  'fortran/bed/gd_bed.f90',
  'fortran/system/gd_ledger.f90',
  'fortran/system/gd_pair_contacts.f90',
  'fortran/system/gd_wall_contacts.f90',
  'fortran/system/gd_torque_contacts.f90',
  'fortran/system/gd_dynamics.f90',
  'fortran/diagnostics/gd_sample.f90',
  'fortran/integrate/gd_step.f90',
  'fortran/integrate/gd_stepper.f90',
  'fortran/integrate/gd_rk4.f90',
  'fortran/integrate/gd_verlet.f90',
  'fortran/integrate/gd_integrate.f90',
  'fortran/run/gd_plan.f90',
  'fortran/run/gd_run.f90',
  'fortran/output/gd_format.f90',
  'fortran/model/gd_model.f90',
  fortran_args: kernel_args,
  dependencies: omp_dep,
  pic: true,
)

# ---- the Python extension (HDF5 stays out of it: h5py brings its own libhdf5)
kernel_wrap = custom_target('_kernelmodule',
  input: 'fortran/api/gd_api.f90',
  output: ['_kernelmodule.c', '_kernel-f2pywrappers.f'],
  command: [py, '-m', 'numpy.f2py', '@INPUT@', '-m', '_kernel', '--lower',
            '--build-dir', '@OUTDIR@'],
)
# gd_registry (the handles of the models Python holds open) is the extension's own: the
# kernel library beneath it keeps no state
py.extension_module('_kernel',
  'fortran/api/gd_registry.f90', 'fortran/api/gd_api.f90', kernel_wrap,
  incdir_f2py / 'fortranobject.c',
  link_with: kernel_lib,
  fortran_args: kernel_args,
  dependencies: [py_dep, np_dep, omp_dep],
  link_language: 'fortran',
  install: true,
  subdir: 'granudamp',
)

# ---- the standalone solver: same kernel, HDF5 Fortran API for output
hdf5_dep = dependency('hdf5', language: 'fortran', required: false)
if not hdf5_dep.found()
  error('granudamp-solve needs the HDF5 Fortran library. On Debian/Ubuntu: ' +
        'apt-get install gfortran libhdf5-dev pkg-config (or run ./scripts/setup.sh)')
endif
# the version, from project() above, and the kernel's CPU: one place for the package and both
# command lines
version_conf = configuration_data({'VERSION': meson.project_version(), 'CPU': build_cpu})
gd_version_f90 = configure_file(input: 'fortran/gd_version.f90.in', output: 'gd_version.f90',
  configuration: version_conf)
executable('granudamp-solve',
  gd_version_f90, 'fortran/gd_os.c', 'fortran/output/gd_hdf5.f90', 'fortran/granudamp_solve.f90',
  link_with: kernel_lib,
  dependencies: [hdf5_dep, omp_dep],
  fortran_args: kernel_args,
  install: true,
)

# ---- the Python package (pure Python files and the built-in cases)
install_subdir('python/granudamp',
  install_dir: py.get_install_dir(),
  exclude_directories: ['__pycache__'],
  exclude_files: ['_version.py.in'],
)
configure_file(input: 'python/granudamp/_version.py.in', output: '_version.py',
  configuration: version_conf,
  install: true, install_dir: py.get_install_dir() / 'granudamp')
