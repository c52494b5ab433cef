#!/usr/bin/python3
"""Seed corpora for the fuzz targets (scripts/fuzz): small valid files of every kind each
reader takes, so the fuzzer starts from inputs that reach deep into the reader.

Usage: make_seeds.py OUT ATLAS   (ATLAS: a small brainmatch atlas folder; its manifest and
graph files are seeds too). Writes OUT/<target>/<name>."""
import base64, gzip, io, json, os, struct, sys, zlib
import numpy as np
import nibabel as nib

out, atlas = sys.argv[1], sys.argv[2]

def put(target, name, data):
    d = os.path.join(out, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)

# NIfTI: the target's first byte chooses the container (odd: the rest is gzip-compressed).
rng = np.random.default_rng(1)
def nifti_bytes(img):
    b = io.BytesIO()
    fh = nib.FileHolder(fileobj=b)
    img.to_file_map({"image": fh, "header": fh})
    return b.getvalue()
aff = np.array([[-1.0, 0, 0, 3], [0, 1.2, 0.1, -4], [0, 0, 0.9, 5], [0, 0, 0, 1]])
vol = (rng.random((6, 5, 4)) * 100).astype(np.float32)
for i, (dtype, cls) in enumerate([(np.uint8, nib.Nifti1Image), (np.int16, nib.Nifti1Image),
                                  (np.float32, nib.Nifti1Image), (np.float64, nib.Nifti2Image),
                                  (np.int32, nib.Nifti2Image), (np.uint16, nib.Nifti1Image)]):
    img = cls(vol.astype(dtype), aff)
    raw = nifti_bytes(img)
    put("nifti", f"{dtype.__name__}-{cls.__name__}.nii", b"\x00" + raw)
    put("nifti", f"{dtype.__name__}-{cls.__name__}.gz", b"\x01" + raw)
img = nib.Nifti1Image(vol, aff)
img.header.set_qform(aff, code=1)
img.header.set_sform(None, code=0)
img.header.set_slope_inter(2.0, -1.0)
put("nifti", "qform-only-scaled.nii", b"\x00" + nifti_bytes(img))
put("nifti", "four-d.nii", b"\x00" + nifti_bytes(nib.Nifti1Image(rng.random((3, 3, 3, 2)).astype(np.float32), aff)))
big_endian = nib.Nifti1Image(vol.astype(">f4"), aff)
put("nifti", "big-endian.nii", b"\x00" + nifti_bytes(big_endian))

# GIFTI: a tetrahedron in each encoding, a label file with a table, a shape file.
pts = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10]], np.float32)
tri = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
def gifti(arrays, labels=""):
    s = ('<?xml version="1.0" encoding="UTF-8"?>\n<!DOCTYPE GIFTI SYSTEM "http://www.nitrc.org/frs/download.php/115/gifti.dtd">\n'
         f'<GIFTI Version="1.0" NumberOfDataArrays="{len(arrays)}">\n<MetaData>\n'
         '<MD><Name><![CDATA[AnatomicalStructurePrimary]]></Name><Value><![CDATA[Cortex]]></Value></MD>\n</MetaData>\n'
         f'<LabelTable>{labels}</LabelTable>\n')
    for intent, a, enc in arrays:
        kind = "NIFTI_TYPE_FLOAT32" if a.dtype == np.float32 else ("NIFTI_TYPE_UINT8" if a.dtype == np.uint8 else "NIFTI_TYPE_INT32")
        dims = "".join(f' Dim{i}="{d}"' for i, d in enumerate(a.shape))
        le = a.astype(a.dtype.newbyteorder("<")).tobytes()
        data = {"ASCII": " ".join(str(v) for v in a.ravel()),
                "Base64Binary": base64.b64encode(le).decode(),
                "GZipBase64Binary": base64.b64encode(zlib.compress(le)).decode()}[enc]
        s += (f'<DataArray Intent="{intent}" DataType="{kind}" ArrayIndexingOrder="RowMajorOrder" '
              f'Dimensionality="{a.ndim}"{dims} Encoding="{enc}" Endian="LittleEndian" ExternalFileName="" ExternalFileOffset="">\n'
              '<MetaData></MetaData>\n')
        if intent == "NIFTI_INTENT_POINTSET":
            s += ('<CoordinateSystemTransformMatrix><DataSpace><![CDATA[NIFTI_XFORM_SCANNER_ANAT]]></DataSpace>'
                  '<TransformedSpace><![CDATA[NIFTI_XFORM_SCANNER_ANAT]]></TransformedSpace>'
                  '<MatrixData>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</MatrixData></CoordinateSystemTransformMatrix>\n')
        s += f"<Data>{data}</Data>\n</DataArray>\n"
    return (s + "</GIFTI>\n").encode()
for enc in ["ASCII", "Base64Binary", "GZipBase64Binary"]:
    put("gifti", f"surface-{enc}.gii", gifti([("NIFTI_INTENT_POINTSET", pts, enc), ("NIFTI_INTENT_TRIANGLE", tri, enc)]))
table = ('<Label Key="0" Red="1" Green="1" Blue="1" Alpha="0"><![CDATA[unknown]]></Label>'
         '<Label Key="1" Red="0.5" Green="0.2" Blue="0.1" Alpha="1"><![CDATA[sulcus-1]]></Label>')
put("gifti", "label.gii", gifti([("NIFTI_INTENT_LABEL", np.array([0, 1, 1, 0], np.int32), "GZipBase64Binary")], table))
put("gifti", "shape-uint8.gii", gifti([("NIFTI_INTENT_SHAPE", np.array([1, 2, 3, 4], np.uint8), "Base64Binary")]))

# The atlas's own files: a real graph, its manifest with and without the file record.
for name in sorted(os.listdir(os.path.join(atlas, "graph"))):
    if name.endswith(".json") and name.startswith("level-"):
        with open(os.path.join(atlas, "graph", name), "rb") as f:
            put("graph_json", name, f.read())
put("graph_json", "empty-graph.json", b'{"level": 0, "nodes": [], "edges": []}')
with open(os.path.join(atlas, "manifest.json"), "rb") as f:
    manifest = f.read()
put("manifest", "manifest.json", manifest)
m = json.loads(manifest)
m.pop("files", None)
put("manifest", "manifest-unchecked.json", json.dumps(m, indent=1).encode())

# Look-up tables: BIDS TSV with and without colours, a mricron list, CRLF, a comment.
put("lut", "bids.tsv", b"index\tname\tcolor\n1\tprecentral\t#ff0000\n2\tpostcentral\t#00ff00\n")
put("lut", "plain.tsv", b"index\tname\n1\ta\n7\tb\n")
put("lut", "mricron.txt", b"1 Precentral_L 2001\n2 Precentral_R 2002\n")
put("lut", "crlf-comment.tsv", b"# made by hand\r\nindex\tname\r\n3\tc\r\n")

# Cohort subject lists (the target makes a.nii.gz, b.nii and dicom/ beside the list).
put("cohort_tsv", "list.tsv", b"subject_id\tpath\nsub-01\ta.nii.gz\n02\tb.nii\n03\tdicom\n")
put("cohort_tsv", "extra-columns.tsv", b"group\tsubject_id\tage\tpath\r\nA\t1\t30\ta.nii.gz\r\n")
