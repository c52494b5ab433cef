#!/usr/bin/python3
"""Makes brainmatch's hostile-input corpus in a folder: the bad files and WORK/cases.json.

Usage: make_corpus.py WORK BRAINMATCH

Every case is a brainmatch command line with what it must get: the exit code and, for a
refusal, a pattern for the one stderr line (`brainmatch: error: ...`, naming the file or the
option). run_corpus.py runs them. Nothing here is a binary blob: every bad file is made from a
tiny phantom (brainmatch phantom) and its atlas, or written from scratch.

Each case is a dict:
  name, kind      unique name; the group it belongs to (docs/reliability.md lists them)
  argv            the arguments after the brainmatch executable
  rc              expected exit code (0: accepted)
  pattern         regular expression the stderr line must match after "brainmatch: error: "
  out             the -o folder: must not exist after a refusal (nor its temporaries)
  expect          (rc 0) paths that must exist afterwards
  quick           seconds within which a refusal "before any work" must come
  signal, after   (kind kill) send this signal at this fraction of the run's own duration, measured
                  by unkilled runs of the same command just before, the fastest of them (a fixed
                  delay let the fast phantom runs finish first on a fast or idle machine;
                  run_corpus.py tries a case again when its run ends before the signal)
  then            (kind kill) a follow-up case run afterwards (e.g. the next run cleans up)
  skip            a reason the case cannot be run here (it then counts as skipped)
"""
import base64
import gzip
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
import nibabel as nib

WORK = os.path.abspath(sys.argv[1])
BM = sys.argv[2]
FX = os.path.join(WORK, "fixtures")
BAD = os.path.join(WORK, "bad")
OUT = os.path.join(WORK, "out")
for d in (BAD, OUT, os.path.join(WORK, "tmp")):  # made afresh; the fixtures are kept
    if os.path.exists(d):
        subprocess.run(["chmod", "-R", "u+rwX", d], check=False)
        shutil.rmtree(d)
for d in (FX, BAD, OUT):
    os.makedirs(d, exist_ok=True)

cases = []
QUICK = 5.0  # seconds: a refusal before any work


def q(path):
    return re.escape(path)


def case(name, kind, argv, rc=2, pattern="", out=None, **extra):
    assert not any(c["name"] == name for c in cases), name
    c = {"name": name, "kind": kind, "argv": [str(a) for a in argv], "rc": rc, "pattern": pattern, "out": out}
    c.update(extra)
    cases.append(c)
    return c


def outdir(name):
    return os.path.join(OUT, name)


def bad(name):
    return os.path.join(BAD, name)


def run_bm(*args):
    r = subprocess.run([BM, *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit("make_corpus: brainmatch %s failed: %s" % (" ".join(map(str, args)), r.stderr.strip()[-500:]))


# ---------------------------------------------------------------- fixtures
# A tiny phantom (the patient), a LUT that starts with a UTF-8 BOM (which must be accepted), and
# an atlas built from the phantom with it.
PH = os.path.join(FX, "phantom")
T1 = os.path.join(PH, "t1.nii.gz")
LABELS = os.path.join(PH, "labels.nii.gz")
ATLAS = os.path.join(FX, "atlas")
LUT_BOM = os.path.join(FX, "lut-bom.tsv")
# (Rebuilt when missing or of another layout: the surface file name is the layout's.)
if not os.path.exists(os.path.join(ATLAS, "manifest.json")) or \
        not os.path.exists(os.path.join(ATLAS, "anat", "sub-t1_white.surf.gii")):
    shutil.rmtree(ATLAS, ignore_errors=True)
    run_bm("phantom", "-o", PH, "--seed", 5, "--sulci", 8, "--voxel-mm", 2)
    with open(LUT_BOM, "w", encoding="utf-8-sig") as f:
        f.write("index\tname\n" + "".join("%d\tsulcus-%d\n" % (i, i) for i in range(1, 9)))
    run_bm("atlas", "build", "--t1", T1, "--labels", LABELS, "--lut", LUT_BOM, "-o", ATLAS)
case("lut_bom_accepted", "lut", ["report", ATLAS], rc=0, expect=[os.path.join(ATLAS, "manifest.json")],
     note="the fixture atlas was built from a LUT that starts with a UTF-8 BOM")

t1_img = nib.load(T1)
T1_DATA = np.asarray(t1_img.dataobj, dtype=np.float32)
AFFINE = t1_img.affine


def nifti_bytes(data, affine=None, version=1, dtype=np.float32):
    cls = nib.Nifti1Image if version == 1 else nib.Nifti2Image
    img = cls(np.asarray(data, dtype=dtype), np.eye(4) if affine is None else affine)
    img.header.set_xyzt_units("mm")
    img.set_qform(img.affine, 1)
    img.set_sform(img.affine, 1)
    return bytearray(img.to_bytes())


# A small valid image (a bright ball): header cases fail at the read, whatever the voxels.
n = 24
x, y, z = np.mgrid[:n, :n, :n] - (n - 1) / 2.0
BALL = np.where(x * x + y * y + z * z < 9.0 ** 2, 100.0, 10.0).astype(np.float32)
BALL1 = bytes(nifti_bytes(BALL))
BALL2 = bytes(nifti_bytes(BALL, version=2))


def write(path, data, gz=None):
    if gz is None:
        gz = path.endswith(".gz")
    with open(path, "wb") as f:
        f.write(gzip.compress(bytes(data), mtime=0) if gz else bytes(data))
    return path


def patch(base, fields):
    b = bytearray(base)
    for offset, fmt, value in fields:
        struct.pack_into("<" + fmt, b, offset, value)
    return b


# ---------------------------------------------------------------- NIfTI-1 header fields
def nifti1(name, fields, pattern, cmd="surface", gz=False, rc=2, extra=(), data=None):
    path = write(bad(name + (".nii.gz" if gz else ".nii")), patch(BALL1 if data is None else data, fields))
    o = outdir(name)
    case(name, "nifti1", [cmd, path, "-o", o, *extra], rc=rc, pattern=q(path) + ".*" + pattern, out=o, quick=QUICK)


nifti1("n1_dim0_zero", [(40, "h", 0)], r"dim\[0\]")
nifti1("n1_dim0_eight", [(40, "h", 8)], r"dim\[0\]", cmd="segment")
nifti1("n1_dim_negative", [(42, "h", -24)], r"size -24 along axis 1")
nifti1("n1_dim_zero", [(44, "h", 0)], r"size 0 along axis 2", cmd="brainmask")
nifti1("n1_two_d", [(46, "h", 1)], r"2-D")
nifti1("n1_dim_huge", [(42, "h", 32767), (44, "h", 32767), (46, "h", 32767)], r"memory budget")
nifti1("n1_datatype_complex", [(70, "h", 32), (72, "h", 64)], r"datatype 32")
nifti1("n1_datatype_rgb", [(70, "h", 128), (72, "h", 24)], r"datatype 128", cmd="isovalue-check")
nifti1("n1_datatype_zero", [(70, "h", 0)], r"datatype 0")
nifti1("n1_bitpix_mismatch", [(72, "h", 8)], r"bitpix")
nifti1("n1_pixdim_zero", [(80, "f", 0.0)], r"pixdim\[1\]")
nifti1("n1_pixdim_negative", [(84, "f", -1.0)], r"pixdim\[2\]", cmd="segment")
nifti1("n1_pixdim_nan", [(88, "f", float("nan"))], r"pixdim\[3\]")
nifti1("n1_pixdim_inf", [(80, "f", float("inf"))], r"pixdim\[1\]")
nifti1("n1_vox_offset_1e30", [(108, "f", 1e30)], r"vox_offset")
nifti1("n1_vox_offset_nan", [(108, "f", float("nan"))], r"vox_offset", gz=True)
nifti1("n1_vox_offset_negative", [(108, "f", -352.0)], r"vox_offset")
nifti1("n1_vox_offset_in_header", [(108, "f", 100.0)], r"vox_offset")
nifti1("n1_vox_offset_fraction", [(108, "f", 352.5)], r"vox_offset")
nifti1("n1_vox_offset_past_end", [(108, "f", 1e6)], r"truncated|vox_offset")
nifti1("n1_scl_slope_overflow", [(112, "f", 3e38)], r"NaN or infinite")
nifti1("n1_quaternion_not_unit", [(254, "h", 0), (256, "f", 1.0), (260, "f", 1.0), (264, "f", 1.0)],
       r"quatern")
nifti1("n1_quaternion_nan", [(254, "h", 0), (256, "f", float("nan"))], r"quatern")
nifti1("n1_sform_singular", [(280 + 4 * i, "f", 0.0) for i in range(12)], r"sform.*singular")
nifti1("n1_sform_nan", [(280, "f", float("nan"))], r"sform.*not finite")
nifti1("n1_bad_magic", [(344, "4s", b"ni1\0")], r"magic", gz=True)
nifti1("n1_magic_garbage", [(344, "4s", b"\xff\xfe\x00\x01")], r"magic")
nifti1("n1_sizeof_hdr", [(0, "i", 1234)], r"header size")
nifti1("n1_truncated_data", [], r"truncated", data=BALL1[: len(BALL1) // 2])
nifti1("n1_header_only", [], r"truncated|too short", data=BALL1[:200])
nifti1("n1_trailing_data", [], r"more|after", data=BALL1 + bytes(4096))
# A uint8 header claiming 1100^3 voxels (1.3 GB on disk and a 5 GB float copy: within the 8 GB
# budget) in a 4 KB file: refused from the file's size (plain) or as the data runs out (gzip),
# before anything that large is allocated (the 4 GiB bound would turn it into bad_alloc).
nifti1("n1_claims_1_3_gb", [(42, "h", 1100), (44, "h", 1100), (46, "h", 1100), (70, "h", 2), (72, "h", 8)],
       r"truncated", data=BALL1[:4096])
nifti1("n1_claims_1_3_gb_gz", [(42, "h", 1100), (44, "h", 1100), (46, "h", 1100), (70, "h", 2), (72, "h", 8)],
       r"truncated", data=BALL1[:4096], gz=True)
# float64 1000x1000x1900: 15 GB of voxels, 7.6 GB as floats (the float copy alone fits 8 GB).
nifti1("n1_float64_15_gb", [(42, "h", 1000), (44, "h", 1000), (46, "h", 1900), (70, "h", 64), (72, "h", 64)],
       r"memory budget|truncated", data=BALL1[:4096])
nan_ball = BALL.copy()
nan_ball[3, 4, 5] = np.nan
nifti1("n1_nan_voxel", [], r"NaN or infinite", data=nifti_bytes(nan_ball), gz=True)
inf_ball = BALL.copy()
inf_ball[3, 4, 5] = np.inf
nifti1("n1_inf_voxel", [], r"NaN or infinite", data=nifti_bytes(inf_ball))
four = np.stack([BALL, BALL, BALL], axis=-1)
nifti1("n1_four_d_no_volume", [], r"--volume", data=nifti_bytes(four))
nifti1("n1_four_d_volume_out_of_range", [], r"--volume 5", data=nifti_bytes(four), extra=["--volume", "5"])
nifti1("n1_three_d_volume_5", [], r"--volume 5", extra=["--volume", "5"])

# ---------------------------------------------------------------- NIfTI-2 header fields
def nifti2(name, fields, pattern, cmd="surface", data=None):
    path = write(bad(name + ".nii"), patch(BALL2 if data is None else data, fields))
    o = outdir(name)
    case(name, "nifti2", [cmd, path, "-o", o], pattern=q(path) + ".*" + pattern, out=o, quick=QUICK)


nifti2("n2_dim_2_32_plus_107", [(24, "q", 2 ** 32 + 107)], r"size 4294967403 along axis 1")
nifti2("n2_dim_2_40", [(24, "q", 2 ** 40), (32, "q", 2 ** 40), (40, "q", 2 ** 40)], r"axis 1|memory budget")
nifti2("n2_dim_negative", [(32, "q", -3)], r"size -3 along axis 2")
nifti2("n2_vox_offset_negative", [(168, "q", -1000)], r"vox_offset")
nifti2("n2_vox_offset_huge", [(168, "q", 2 ** 62)], r"vox_offset|truncated")
nifti2("n2_bad_magic", [(4, "8s", b"n+3\0\r\n\x1a\n")], r"magic")
nifti2("n2_pixdim_nan", [(112, "d", float("nan"))], r"pixdim\[1\]")
nifti2("n2_datatype_float128", [(12, "h", 1536), (14, "h", 128)], r"datatype 1536")
nifti2("n2_truncated_header", [], r"truncated", data=BALL2[:400])

# ---------------------------------------------------------------- gzip faults
GZ = gzip.compress(BALL1, mtime=0)


def gz_case(name, data, pattern, cmd="surface", rc=2):
    path = write(bad(name + ".nii.gz"), data, gz=False)
    o = outdir(name)
    case(name, "gzip", [cmd, path, "-o", o], rc=rc, pattern=q(path) + ".*" + pattern, out=o, quick=QUICK)


def flipped(data, at):
    b = bytearray(data)
    b[at] ^= 0xFF
    return b


gz_case("gz_truncated_data", GZ[: len(GZ) // 2], r"truncated|corrupt")
gz_case("gz_truncated_header", GZ[:30], r"truncated|too short|corrupt")
gz_case("gz_no_trailer", GZ[:-8], r"trailer|truncated|corrupt")
gz_case("gz_half_trailer", GZ[:-3], r"trailer|truncated|corrupt", cmd="segment")
gz_case("gz_bad_crc", flipped(GZ, len(GZ) - 6), r"corrupt")
gz_case("gz_bad_length", flipped(GZ, len(GZ) - 2), r"corrupt")
gz_case("gz_bad_deflate", flipped(GZ, len(GZ) // 2), r"corrupt")
gz_case("gz_concatenated", GZ + gzip.compress(bytes(4096), mtime=0), r"more|after")
gz_case("gz_only_magic", b"\x1f\x8b\x08\x00" + bytes(6), r"corrupt|too short|truncated")
gz_case("gz_text_named_nii_gz", b"This is a text file, not an image.\n" * 40, r"not a NIfTI|header size")

# ---------------------------------------------------------------- file-system oddities
def fs_case(name, image, pattern, cmd="surface", o=None, rc=2, **extra):
    o = outdir(name) if o is None else o
    c = case(name, "filesystem", [cmd, image, "-o", o], rc=rc, pattern=pattern, out=o, quick=QUICK, **extra)
    return c


empty_dir = bad("empty-folder")
os.makedirs(empty_dir, exist_ok=True)
fs_case("fs_empty_folder", empty_dir, q(empty_dir) + r".*folder without DICOM")
junk_dir = bad("junk-dicom")
os.makedirs(junk_dir, exist_ok=True)
for i in range(3):
    with open(os.path.join(junk_dir, "IM%04d.dcm" % i), "wb") as f:
        f.write(bytes(128) + b"DICM" + os.urandom(600))
fs_case("fs_junk_dicom_folder", junk_dir, q(junk_dir) + r".*DICOM")
fifo = bad("pipe.nii.gz")
if not os.path.exists(fifo):
    os.mkfifo(fifo)
fs_case("fs_named_pipe", fifo, q(fifo) + r".*not a regular file")
fs_case("fs_dev_zero", "/dev/zero", r"/dev/zero.*not a regular file")
unreadable = write(bad("unreadable.nii.gz"), GZ, gz=False)
os.chmod(unreadable, 0)
fs_case("fs_unreadable", unreadable, q(unreadable) + r".*(readable|permission)",
        skip="running as root: every file is readable" if os.geteuid() == 0 else None)
loop_a, loop_b = bad("loop-a.nii"), bad("loop-b.nii")
for src, dst in ((loop_b, loop_a), (loop_a, loop_b)):
    if not os.path.islink(dst):
        os.symlink(src, dst)
fs_case("fs_symlink_loop", loop_a, q(loop_a) + r".*(symbolic link|no such file)")
empty_file = write(bad("empty.nii.gz"), b"", gz=False)
fs_case("fs_empty_file", empty_file, q(empty_file) + r".*(too short|empty)")
fs_case("fs_missing_file", bad("no-such-file.nii.gz"), q(bad("no-such-file.nii.gz")) + r".*no such file")
random_file = write(bad("random.dat"), np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8).tobytes())
fs_case("fs_random_bytes_unknown_type", random_file, q(random_file) + r".*not an image")
a_file = write(bad("a-file"), b"x\n")
# -o at something that exists and must stay as it is (keep_out: the path is there before).
fs_case("fs_out_is_a_file", T1, q(a_file) + r".*not a folder", o=a_file, keep_out=True)
case("fs_out_is_the_atlas", "filesystem", ["transfer", T1, "--atlas", ATLAS, "-o", ATLAS],
     pattern=q(ATLAS) + r".*inside the input", out=ATLAS, quick=QUICK, keep_out=True)
case("fs_out_inside_the_atlas", "filesystem", ["transfer", T1, "--atlas", ATLAS, "-o", os.path.join(ATLAS, "qc")],
     pattern=r"inside the input", out=os.path.join(ATLAS, "qc"), quick=QUICK, keep_out=True)
fs_case("fs_out_is_the_input", T1, q(T1) + r".*(not a folder|inside the input)", o=T1, keep_out=True)
fs_case("fs_out_holds_the_input", T1, q(PH) + r".*holds the input", o=PH, cmd="segment", keep_out=True)
# An I/O failure (exit 1), before any work.
fs_case("fs_out_in_proc", T1, r"/proc/brainmatch-corpus.*(writable|cannot create)", o="/proc/brainmatch-corpus", rc=1)
fs_case("fs_out_empty_name", T1, r"-o: empty output folder", o="")
mine = os.path.join(OUT, "fs_out_other_files")
os.makedirs(mine, exist_ok=True)
with open(os.path.join(mine, "thesis.txt"), "w") as f:
    f.write("my thesis\n")
fs_case("fs_out_other_files", T1, q(mine) + r".*not a brainmatch output", o=mine, keep_out=True)
# Earlier brainmatch outputs with a *file* named qc / labels where the new run writes a folder:
# the new output replaces the old one as a unit (exit 0, qc/ a folder).
old = os.path.join(OUT, "fs_file_named_qc")
os.makedirs(old, exist_ok=True)
for marker, text in (("run.json", "{}\n"), ("qc", "a file\n")):
    with open(os.path.join(old, marker), "w") as f:
        f.write(text)
case("fs_file_named_qc_in_out", "filesystem", ["brainmask", T1, "-o", old, "--no-bias-correction"], rc=0,
     out=old, expect=[os.path.join(old, "qc", "brainmask.png")])
old2 = os.path.join(OUT, "fs_file_named_labels")
os.makedirs(old2, exist_ok=True)
for marker, text in (("sulci.json", "{}\n"), ("labels.nii.gz", "x"), ("t1.nii.gz", "x")):
    with open(os.path.join(old2, marker), "w") as f:
        f.write(text)
os.makedirs(os.path.join(old2, "labels.nii.gz.d"), exist_ok=True)
case("fs_phantom_replaces_old", "filesystem", ["phantom", "-o", old2, "--seed", 3, "--sulci", 6, "--voxel-mm", 2],
     rc=0, out=old2, expect=[os.path.join(old2, "t1.nii.gz")], absent=[os.path.join(old2, "labels.nii.gz.d")])

# ---------------------------------------------------------------- ITK formats
def itk_case(name, text, pattern):
    path = write(bad(name), text.encode() if isinstance(text, str) else text)
    o = outdir(name.replace(".", "_"))
    case("itk_" + name.replace(".", "_"), "itk", ["surface", path, "-o", o], pattern=q(path) + ".*" + pattern,
         out=o, quick=QUICK, clean_tmp=True)


itk_case("garbage.mha", os.urandom(2048), r"(cannot read|not an image)")
itk_case("header-junk.mha", "ObjectType = Image\nNDims = 3\nDimSize = 10 10 zz\nElementType = MET_FLOAT\n"
         "ElementDataFile = LOCAL\n" + "x" * 100, r"(cannot read|not an image|corrupt)")
itk_case("missing-raw.mhd", "ObjectType = Image\nNDims = 3\nDimSize = 10 10 10\nElementType = MET_FLOAT\n"
         "ElementDataFile = nothere.raw\n", r"(cannot read|truncated|corrupt)")
itk_case("huge.mha", "ObjectType = Image\nNDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_UCHAR\n"
         "ElementDataFile = LOCAL\n", r"memory budget")
itk_case("two-d.mha", "ObjectType = Image\nNDims = 2\nDimSize = 10 10\nElementType = MET_UCHAR\n"
         "ElementDataFile = LOCAL\n" + "x" * 100, r"2-D")
itk_case("rgb.mha", "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementNumberOfChannels = 3\n"
         "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n" + "x" * 192, r"components")
itk_case("garbage.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 10 10 zz\nencoding: raw\n\n" + "x" * 64,
         r"(cannot read|not an image|corrupt)")
itk_case("truncated.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 10 10 10\nencoding: raw\n\n" + "x" * 64,
         r"(cannot read|truncated|corrupt)")
itk_case("garbage.mnc", os.urandom(4096), r"not a MINC file")
itk_case("gzip.mnc", gzip.compress(os.urandom(4096)), r"not a MINC file")
itk_case("fake-hdf5.mnc", b"\x89HDF\r\n\x1a\n" + os.urandom(4096), r"(cannot read|not an image)")

# ---------------------------------------------------------------- GIFTI, read by compare from a copy of the atlas folder
def copy_atlas(name):
    dst = os.path.join(BAD, name)
    if os.path.exists(dst):
        shutil.rmtree(dst)
    shutil.copytree(ATLAS, dst)
    return dst


def edit(path, fn):
    with open(path, "r", encoding="utf-8", errors="surrogateescape") as f:
        text = f.read()
    new = fn(text)
    assert new != text, path
    with open(path, "w", encoding="utf-8", errors="surrogateescape") as f:
        f.write(new)


SURF = os.path.join("anat", "sub-t1_den-level1_white.surf.gii")
SULCI = os.path.join("anat", "sub-t1_den-level1_desc-sulci_dseg.label.gii")


def gifti_case(name, rel, fn, pattern, kind="gifti"):
    a = copy_atlas(name)
    path = os.path.join(a, rel)
    edit(path, fn)
    o = outdir(name)
    case(name, kind, ["compare", a, ATLAS, "-o", o], pattern=q(path) + ".*" + pattern, out=o, quick=QUICK)


def sub_first(old, new):
    return lambda t: re.sub(old, new, t, count=1)


def data_arrays(text):
    return [m for m in re.finditer(r"<DataArray([^>]*)>(.*?)</DataArray>", text, re.S)]


def recode_array(index, fn):
    """Decodes DataArray `index` (GZipBase64Binary), applies fn to its numpy array, re-encodes."""
    def apply(text):
        m = data_arrays(text)[index]
        attrs, body = m.group(1), m.group(2)
        dtype = np.float32 if "FLOAT32" in attrs else np.int32
        d = re.search(r"<Data>(.*?)</Data>", body, re.S)
        values = np.frombuffer(zlib.decompress(base64.b64decode(d.group(1).strip())), dtype=dtype).copy()
        fn(values)
        enc = base64.b64encode(zlib.compress(values.tobytes())).decode()
        new_body = body[: d.start(1)] + enc + body[d.end(1):]
        return text[: m.start(2)] + new_body + text[m.end(2):]
    return apply


gifti_case("gii_dim0_abc", SURF, sub_first(r'Dim0="\d+"', 'Dim0="abc"'), r'Dim0="abc"')
gifti_case("gii_dim0_empty", SURF, sub_first(r'Dim0="\d+"', 'Dim0=""'), r'Dim0=""')
gifti_case("gii_dim0_negative", SURF, sub_first(r'Dim0="\d+"', 'Dim0="-5"'), r'Dim0="-5"')
gifti_case("gii_dim0_overflow", SURF, sub_first(r'Dim0="\d+"', 'Dim0="99999999999999999999"'), r"Dim0")
gifti_case("gii_dim0_huge", SURF, sub_first(r'Dim0="\d+"', 'Dim0="2000000000"'), r"claims 2000000000")
gifti_case("gii_dimensionality_x", SURF, sub_first(r'Dimensionality="\d"', 'Dimensionality="x"'), r"Dimensionality")
gifti_case("gii_dimensionality_3", SURF, sub_first(r'Dimensionality="\d"', 'Dimensionality="3"'), r"Dimensionality")
gifti_case("gii_datatype_unknown", SURF, sub_first(r'DataType="NIFTI_TYPE_FLOAT32"', 'DataType="NIFTI_TYPE_COMPLEX64"'),
           r"DataType")
gifti_case("gii_datatype_float64", SURF, sub_first(r'DataType="NIFTI_TYPE_INT32"', 'DataType="NIFTI_TYPE_FLOAT64"'),
           r"DataType")
gifti_case("gii_encoding_external", SURF, sub_first(r'Encoding="GZipBase64Binary"', 'Encoding="ExternalFileBinary"'),
           r"Encoding")
gifti_case("gii_encoding_bogus", SURF, sub_first(r'Encoding="GZipBase64Binary"', 'Encoding="Bogus"'), r"Encoding")
gifti_case("gii_base64_garbage", SURF, sub_first(r"<Data>[^<]{8}", "<Data>!!!!####"), r"base64|corrupt|damaged")
gifti_case("gii_gzip_truncated", SURF,
           lambda t: re.sub(r"<Data>([^<]*)</Data>", lambda m: "<Data>" + m.group(1)[: len(m.group(1)) // 2] + "</Data>",
                            t, count=1), r"corrupt|damaged|truncated")
gifti_case("gii_unclosed_array", SURF, lambda t: t[: t.rfind("</DataArray>")], r"truncated|unclosed")
gifti_case("gii_not_gifti", SURF, lambda t: "<html>hello</html>\n", r"not a GIFTI")
gifti_case("gii_empty_file", SURF, lambda t: "", r"not a GIFTI|empty")
gifti_case("gii_nan_vertex", SURF, recode_array(0, lambda v: v.__setitem__(5, np.nan)), r"NaN|not finite")
gifti_case("gii_inf_vertex", SURF, recode_array(0, lambda v: v.__setitem__(0, np.inf)), r"NaN|not finite|infinite")
gifti_case("gii_triangle_out_of_range", SURF, recode_array(1, lambda v: v.__setitem__(2, 10 ** 8)), r"triangle.*missing vertex")
gifti_case("gii_triangle_negative", SURF, recode_array(1, lambda v: v.__setitem__(4, -1)), r"triangle.*missing vertex")
gifti_case("gii_label_key_abc", SULCI, sub_first(r'Key="\d+"', 'Key="abc"'), r'Key="abc"')
gifti_case("gii_label_red_red", SULCI, sub_first(r'Red="[^"]*"', 'Red="red"'), r'Red="red"')
gifti_case("gii_sulcus_id_out_of_range", SULCI, recode_array(0, lambda v: v.__setitem__(0, 999)), r"sulcus|999")
gifti_case("gii_sulci_wrong_count", SULCI, sub_first(r'Dim0="(\d+)"', 'Dim0="3"'), r"one sulcus id per vertex|size|corrupt")

# ---------------------------------------------------------------- graph JSON
GRAPH = os.path.join("graph", "level-1.json")


def graph_case(name, fn, pattern):
    def apply(text):
        g = json.loads(text)
        r = fn(g)
        return (r if isinstance(r, str) else json.dumps(g)) + "\n"
    gifti_case(name, GRAPH, apply, pattern, kind="graph")


graph_case("graph_not_json", lambda g: "{nodes: [", r"not a brainmatch sulcus graph")
graph_case("graph_nodes_string", lambda g: g.__setitem__("nodes", "many"), r"not a brainmatch sulcus graph")
graph_case("graph_node_missing_field", lambda g: g["nodes"][0].pop("centroid"), r"not a brainmatch sulcus graph")
graph_case("graph_ids_out_of_order", lambda g: g["nodes"][0].__setitem__("id", 7), r"sulcus ids")
graph_case("graph_edge_to_missing_node", lambda g: g["edges"].append(dict(g["edges"][0] if g["edges"] else {
    "steps": 1, "gap_mm": 1.0, "contact_length_mm": 0.0, "pass_depth_mm": 0.0}, source=1, target=999)),
    r"edge|999")
graph_case("graph_parent_missing", lambda g: g["nodes"][0].__setitem__("parent", 99999), r"parent|99999")
graph_case("graph_centroid_short", lambda g: g["nodes"][0].__setitem__("centroid", [1.0]), r"not a brainmatch sulcus graph")
graph_case("graph_top_level_array", lambda g: "[1, 2, 3]", r"not a brainmatch sulcus graph")

# ---------------------------------------------------------------- atlas manifest (transfer --atlas)
def manifest_case(name, fn, pattern, rel="manifest.json"):
    a = copy_atlas(name)
    path = os.path.join(a, rel)
    if fn is None:
        os.remove(path)
    else:
        edit(path, fn)
    o = outdir(name)
    case(name, "manifest", ["transfer", T1, "--atlas", a, "-o", o, "--no-pictures"],
         pattern=q(os.path.join(a, "manifest.json" if rel == "manifest.json" else rel)) + ".*" + pattern, out=o,
         quick=QUICK)


def jedit(fn):
    def apply(text):
        m = json.loads(text)
        r = fn(m)
        return (r if isinstance(r, str) else json.dumps(m, indent=1)) + "\n"
    return apply


manifest_case("manifest_missing", None, r"missing")
manifest_case("manifest_not_json", lambda t: t[: len(t) // 2], r"not valid JSON")
manifest_case("manifest_empty", lambda t: " ", r"not valid JSON")
manifest_case("manifest_array", jedit(lambda m: "[]"), r"not a brainmatch atlas")
manifest_case("manifest_no_levels", jedit(lambda m: m.pop("levels")), r"`levels` is missing")
manifest_case("manifest_levels_string", jedit(lambda m: m.__setitem__("levels", "4")), r"`levels` is not an integer")
manifest_case("manifest_levels_negative", jedit(lambda m: m.__setitem__("levels", -1)), r"`levels`")
manifest_case("manifest_levels_huge", jedit(lambda m: m.__setitem__("levels", 10 ** 12)), r"`levels`")
manifest_case("manifest_version_other", jedit(lambda m: m.__setitem__("format_version", 99)), r"version 99")
manifest_case("manifest_format_other", jedit(lambda m: m.__setitem__("format", "nifti")), r"not a brainmatch atlas")
manifest_case("manifest_files_string", jedit(lambda m: m.__setitem__("files", "all")), r"`files`")
manifest_case("manifest_volume_labels_string", jedit(lambda m: m.__setitem__("volume_labels", "1-8")), r"volume_labels")
manifest_case("manifest_ribbon_coverage_string", jedit(lambda m: m.__setitem__("ribbon_coverage", "full")),
              r"ribbon_coverage")
manifest_case("atlas_file_missing", None, r"missing", rel=SURF)
manifest_case("atlas_file_changed", lambda t: t.replace("<GIFTI", "<GIFTI ", 1), r"changed since", rel=SURF)

# ---------------------------------------------------------------- LUT and label maps (atlas build)
def build_case(name, kind, lut_text, pattern, labels=LABELS, t1=T1, extra=(), lut_encoding="utf-8"):
    lut = os.path.join(BAD, name + ".tsv")
    if lut_text is not None:
        with open(lut, "w", encoding=lut_encoding) as f:
            f.write(lut_text)
    o = outdir(name)
    case(name, kind, ["atlas", "build", "--t1", t1, "--labels", labels, "--lut", lut, "-o", o, *extra],
         pattern=pattern.replace("LUT", q(lut)), out=o, quick=QUICK)


GOOD_ROWS = "".join("%d\tsulcus-%d\n" % (i, i) for i in range(1, 9))
build_case("lut_missing", "lut", None, r"LUT.*missing")
build_case("lut_empty", "lut", "", r"LUT.*(empty|no entr)")
build_case("lut_duplicate_index", "lut", "index\tname\n" + GOOD_ROWS + "3\tagain\n", r"LUT.*index 3 appears twice")
build_case("lut_negative_index", "lut", "index\tname\n-4\tminus\n" + GOOD_ROWS, r"LUT.*-4")
build_case("lut_non_integer_index", "lut", "index\tname\n1.5\thalf\n" + GOOD_ROWS, r"LUT.*1\.5")
build_case("lut_text_index", "lut", "index\tname\nabc\tletters\n" + GOOD_ROWS, r"LUT.*abc")
build_case("lut_bad_colour", "lut", "index\tname\tcolor\n1\ta\t#zzzzzz\n", r"LUT.*#zzzzzz")
build_case("lut_bom_duplicate", "lut", "index\tname\n1\ta\n1\tb\n", r"LUT.*index 1 appears twice", lut_encoding="utf-8-sig")


def label_map(name, data, affine=AFFINE):
    path = os.path.join(BAD, name + ".nii.gz")
    nib.save(nib.Nifti1Image(data, affine), path)
    return path


lab = np.asarray(nib.load(LABELS).dataobj)
build_case("labels_float_fractions", "labels", "index\tname\n" + GOOD_ROWS, r"labels_float_fractions.*(integer|whole)",
           labels=label_map("labels_float_fractions", (lab.astype(np.float32) * 0.75)))
build_case("labels_negative", "labels", "index\tname\n" + GOOD_ROWS, r"labels_negative.*-7.*not a label",
           labels=label_map("labels_negative", -lab.astype(np.int16)))
build_case("labels_other_grid", "labels", "index\tname\n" + GOOD_ROWS, r"labels_other_grid.*grid",
           labels=label_map("labels_other_grid", lab[:-2].astype(np.int16)))
build_case("labels_four_d", "labels", "index\tname\n" + GOOD_ROWS, r"labels_four_d.*(4-D|volumes)",
           labels=label_map("labels_four_d", np.stack([lab, lab], axis=-1).astype(np.int16)))
build_case("labels_not_in_lut", "labels", "index\tname\n1\tone\n", r"(LUT|labels).*(no entry|not in)")

# ---------------------------------------------------------------- cohort TSV and BIDS folders (slurm --dry-run: plan only)
def cohort_case(name, source, pattern, rc=2, **extra):
    o = outdir(name)
    case(name, "cohort", ["cohort", source, "-o", o, "--atlas", ATLAS, "--engine", "slurm", "--dry-run"], rc=rc,
         pattern=pattern, out=o, quick=QUICK, **extra)


def tsv(name, text, encoding="utf-8"):
    path = os.path.join(BAD, name + ".tsv")
    with open(path, "w", encoding=encoding) as f:
        f.write(text)
    return path


bom_list = tsv("cohort_bom", "subject_id\tpath\nsub-01\t%s\n" % T1, encoding="utf-8-sig")
o = outdir("cohort_tsv_bom_accepted")
case("cohort_tsv_bom_accepted", "cohort", ["cohort", bom_list, "-o", o, "--atlas", ATLAS, "--engine", "slurm",
                                           "--dry-run"], rc=0, out=o, expect=[os.path.join(o, "code", "cohort.json")])
p = tsv("cohort_duplicate", "subject_id\tpath\nsub-01\t%s\nsub-01\t%s\n" % (T1, T1))
cohort_case("cohort_tsv_duplicate_id", p, q(p) + r".*duplicate subject_id")
p = tsv("cohort_traversal", "subject_id\tpath\n../x\t%s\n" % T1)
cohort_case("cohort_tsv_traversal_id", p, q(p) + r".*\.\./x")
p = tsv("cohort_slash", "subject_id\tpath\nsub-01/../../etc\t%s\n" % T1)
cohort_case("cohort_tsv_slash_id", p, q(p) + r".*sub-01/")
p = tsv("cohort_no_path_column", "subject_id\tfile\nsub-01\t%s\n" % T1)
cohort_case("cohort_tsv_no_path_column", p, q(p) + r".*path")
p = tsv("cohort_missing_image", "subject_id\tpath\nsub-01\t/no/such/t1.nii.gz\n")
cohort_case("cohort_tsv_missing_image", p, q(p) + r".*does not exist")
p = tsv("cohort_empty", "")
cohort_case("cohort_tsv_empty", p, q(p) + r".*empty")
p = tsv("cohort_header_only", "subject_id\tpath\n")
cohort_case("cohort_tsv_no_subjects", p, q(p) + r".*no subjects")
bids = os.path.join(BAD, "bids-two-t1")
os.makedirs(os.path.join(bids, "sub-01", "anat"), exist_ok=True)
for k in ("run-1", "run-2"):
    shutil.copy(T1, os.path.join(bids, "sub-01", "anat", "sub-01_%s_T1w.nii.gz" % k))
# Of two T1w the rule picks one; a filter file that matches neither is refused.
flt = os.path.join(BAD, "filter-run-3.json")
with open(flt, "w") as f:
    f.write('{"t1w": {"run": 3}}\n')
cohort_case("cohort_bids_filter_matches_none", bids, r"none of the 2 T1w images of sub-01")
cases[-1]["argv"] += ["--bids-filter-file", flt]
flt = os.path.join(BAD, "filter-bad-key.json")
with open(flt, "w") as f:
    f.write('{"t1w": {"colour": "red"}}\n')
cohort_case("cohort_bids_filter_bad_key", bids, q(flt) + r'.*"colour" is not a BIDS entity')
cases[-1]["argv"] += ["--bids-filter-file", flt]
bids2 = os.path.join(BAD, "bids-empty")
os.makedirs(bids2, exist_ok=True)
cohort_case("cohort_bids_no_subjects", bids2, q(bids2) + r".*no sub-")
cohort_case("cohort_unknown_participant", bids, r"--participant-label 99",
            )
cases[-1]["argv"] += ["--participant-label", "99"]
cohort_case("cohort_missing_input", bad("no-such-dataset"), r"does not exist")
cohort_case("cohort_slurm_time_bogus", bom_list, r"--slurm-time")
cases[-1]["argv"] += ["--slurm-time", "forever"]

# ---------------------------------------------------------------- options
def opt_case(name, argv, pattern, rc=2):
    o = outdir(name)
    argv = [a if a != "OUT" else o for a in argv]
    case(name, "options", argv, rc=rc, pattern=pattern, out=o, quick=QUICK)


opt_case("opt_iso_negative", ["surface", T1, "-o", "OUT", "--iso", "-5"], r"--iso")
opt_case("opt_iso_nan", ["surface", T1, "-o", "OUT", "--iso", "nan"], r"--iso")
opt_case("opt_iso_inf", ["segment", T1, "-o", "OUT", "--iso", "inf"], r"--iso")
opt_case("opt_isovalue_check_nan", ["isovalue-check", T1, "-o", "OUT", "--iso", "80,nan"], r"--iso")
opt_case("opt_levels_empty", ["surface", T1, "-o", "OUT", "--levels", ""], r"--levels")
opt_case("opt_levels_tiny", ["surface", T1, "-o", "OUT", "--levels", "100,1e-9"], r"--levels")
opt_case("opt_levels_increasing", ["surface", T1, "-o", "OUT", "--levels", "50,100"], r"--levels")
opt_case("opt_levels_empty_item", ["segment", T1, "-o", "OUT", "--levels", "100,,50"], r"--levels")
opt_case("opt_levels_text", ["surface", T1, "-o", "OUT", "--levels", "100,half"], r"--levels.*half")
opt_case("opt_graph_gap_negative", ["segment", T1, "-o", "OUT", "--graph-gap-mm", "-5"], r"--graph-gap-mm")
opt_case("opt_graph_gap_nan", ["segment", T1, "-o", "OUT", "--graph-gap-mm", "nan"], r"--graph-gap-mm")
opt_case("opt_min_sulcus_area_negative", ["segment", T1, "-o", "OUT", "--min-sulcus-area", "-1"], r"--min-sulcus-area")
opt_case("opt_volume_negative", ["surface", T1, "-o", "OUT", "--volume", "-2"], r"--volume")
opt_case("opt_max_memory_zero", ["surface", T1, "-o", "OUT", "--max-memory-gb", "0"], r"--max-memory-gb")
opt_case("opt_max_memory_nan", ["surface", T1, "-o", "OUT", "--max-memory-gb", "nan"], r"--max-memory-gb")
opt_case("opt_threads_negative", ["segment", T1, "-o", "OUT", "--threads", "-1"], r"--threads")
opt_case("opt_smooth_sigma_negative", ["surface", T1, "-o", "OUT", "--smooth-sigma", "-1"], r"--smooth-sigma")
opt_case("opt_smooth_sigma_nan", ["surface", T1, "-o", "OUT", "--smooth-sigma", "nan"], r"--smooth-sigma")
opt_case("opt_smooth_sigma_1e6", ["surface", T1, "-o", "OUT", "--smooth-sigma", "1e6"], r"--smooth-sigma")
opt_case("opt_ribbon_zero", ["transfer", T1, "--atlas", ATLAS, "-o", "OUT", "--ribbon-mm", "0"], r"--ribbon-mm")
opt_case("opt_reverse_pairs_negative", ["transfer", T1, "--atlas", ATLAS, "-o", "OUT", "--reverse-pairs", "-1"],
         r"--reverse-pairs")
opt_case("opt_volume_reach_negative", ["transfer", T1, "--atlas", ATLAS, "-o", "OUT", "--volume-reach-mm", "-1"],
         r"--volume-reach-mm")
opt_case("opt_volume_fill_nan", ["transfer", T1, "--atlas", ATLAS, "-o", "OUT", "--volume-fill-mm", "nan"],
         r"--volume-fill-mm")
opt_case("opt_surface_bogus", ["surface", T1, "-o", "OUT", "--surface", "grey"], r"--surface")
opt_case("opt_phantom_seed_negative", ["phantom", "-o", "OUT", "--seed", "-1"], r"--seed")
opt_case("opt_phantom_sulci_3", ["phantom", "-o", "OUT", "--sulci", "3"], r"--sulci")
opt_case("opt_phantom_voxel_zero", ["phantom", "-o", "OUT", "--voxel-mm", "0"], r"--voxel-mm")
opt_case("opt_phantom_voxel_nan", ["phantom", "-o", "OUT", "--voxel-mm", "nan"], r"--voxel-mm")
opt_case("opt_phantom_spacing_two", ["phantom", "-o", "OUT", "--spacing", "1,2"], r"--spacing")
opt_case("opt_phantom_noise_negative", ["phantom", "-o", "OUT", "--noise", "-1"], r"--noise")
opt_case("opt_phantom_deform_huge", ["phantom", "-o", "OUT", "--deform-mm", "1e9"], r"--deform-mm")
opt_case("opt_cohort_jobs_negative", ["cohort", bom_list, "-o", "OUT", "--atlas", ATLAS, "--jobs", "-1"], r"--jobs")
opt_case("opt_unknown_command", ["frobnicate"], r"unknown command 'frobnicate'")
opt_case("opt_unknown_option", ["surface", T1, "-o", "OUT", "--bogus", "1"], r"unknown option --bogus")
opt_case("opt_label_kind_bogus", ["atlas", "build", "--t1", T1, "--labels", LABELS, "--lut", LUT_BOM, "-o", "OUT",
                                  "--label-kind", "mesh"], r"--label-kind")

# ---------------------------------------------------------------- non-brain images (transfer refuses them)
def nonbrain(name, data, pattern, affine=AFFINE, quick=20.0, cmd="transfer"):
    path = os.path.join(BAD, name + ".nii.gz")
    nib.save(nib.Nifti1Image(np.asarray(data), affine), path)
    o = outdir(name)
    argv = [cmd, path, "-o", o] + (["--atlas", ATLAS, "--no-pictures"] if cmd == "transfer" else [])
    case(name, "nonbrain", argv, pattern=q(path) + ".*" + pattern, out=o, quick=quick)


rng = np.random.default_rng(11)
nonbrain("nb_uniform_noise", rng.random(T1_DATA.shape, dtype=np.float32) * 1000, r"noise|not .*brain|T1")
nonbrain("nb_label_map_as_t1", lab.astype(np.int16), r"label map|mask|[0-9] ml")
half = T1_DATA.copy()
half[: half.shape[0] // 2] = 0
# Half of the 1.8 L phantom (0.9 L) passes the 800-2500 ml bound; its width over length does not.
nonbrain("nb_one_hemisphere", half, r"one hemisphere or a crop")
nonbrain("nb_t2_like", np.where(T1_DATA > 0, T1_DATA.max() - T1_DATA, 0).astype(np.float32), r"T2|contrast|brain")
# Refused after the segmentation (too few coarse sulci for the atlas), so the stage lines come first.
cases[-1]["progress_ok"] = True
nonbrain("nb_constant", np.full(T1_DATA.shape, 7.0, np.float32), r"same value|constant", quick=QUICK)
tiny = np.zeros((3, 3, 3), np.float32)
tiny[1, 1, 1] = 100
nonbrain("nb_tiny_3x3x3", tiny, r"brain voxels|too small|3x3x3", quick=QUICK)
nonbrain("nb_tiny_3x3x3_surface", tiny, r"brain voxels|too small|3x3x3", quick=QUICK, cmd="surface")
nonbrain("nb_all_zero_but_one", np.pad(tiny, 20), r"brain voxels|too small|brain", quick=QUICK)
case("nb_smooth_sigma_huge", "nonbrain", ["surface", T1, "-o", outdir("nb_smooth_sigma_huge"), "--smooth-sigma", "500"],
     pattern=r"--smooth-sigma", out=outdir("nb_smooth_sigma_huge"), quick=20.0)

# ---------------------------------------------------------------- kills during a run
def kill_case(name, sig, after, argv_fn, **extra):
    o = outdir(name)
    case(name, "kill", argv_fn(o), rc=-sig, out=o, signal=sig, after=after, **extra)


kill_case("kill_term_segment_early", 15, 0.3, lambda o: ["segment", T1, "-o", o, "--no-pictures"])
kill_case("kill_term_segment_late", 15, 0.7, lambda o: ["segment", T1, "-o", o])
kill_case("kill_int_transfer", 2, 0.6, lambda o: ["transfer", T1, "--atlas", ATLAS, "-o", o, "--no-pictures"])
kill_case("kill_term_phantom", 15, 0.4, lambda o: ["phantom", "-o", o, "--seed", 2, "--voxel-mm", 0.8])
kill_case("kill_kill_segment_then_rerun", 9, 0.5, lambda o: ["segment", T1, "-o", o, "--no-pictures"],
          then={"argv": ["phantom", "-o", outdir("kill_kill_segment_then_rerun"), "--seed", 3, "--sulci", 6,
                         "--voxel-mm", 2],
                "rc": 0})

with open(os.path.join(WORK, "cases.json"), "w") as f:
    json.dump(cases, f, indent=1)
print("make_corpus: %d cases in %s" % (len(cases), os.path.join(WORK, "cases.json")))
