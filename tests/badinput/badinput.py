#!/usr/bin/env python3
"""The bad-input matrix (issue 12): generated cases over every frame-consuming program.

For each program a valid base stream of the types it consumes is built (by the real upstream
programs where that is cheap: plp-extract, dnn-pspp, render, mlfit; else from the schema with
tests/frames.py), checked to run cleanly, and then broken in every way the generator knows:
empty, random, truncated, cut between frames (no END), corrupt CRC, bad END, frames after END,
unknown types, decreasing timestamps, NaN/+Inf/-Inf and 3e38 in every float field of every type
the program consumes (first and last element), absurd counts, and bad options.

Every case asserts: no crash or timeout; exit 0, 1 (runtime) or 2 (usage) as the class wants;
on exit 1/2 exactly one stderr line "PROG: ..." (matching the class's reason where it has one);
stdout empty or whole valid frames (framecat --validate --partial). Prints PASS/FAIL/SKIP lines
as tests/cmd/lib.sh does.

Usage: badinput.py [--sample N] [--list] [--only PROG,...] [--class CLS,...] [--budget FILE]
  --class C   only the cases of these classes (empty, random, ..., large) of each program
  --sample N  run N cases chosen evenly over the matrix (every class of every program stays
              represented: the suite runs a sample, `make badinput` the whole matrix)
  --budget F  also the 'large' class (a 10 MB random input for every program, frame headers
              claiming 4 GiB and 64 MiB payloads, 10 MB of unknown frames, huge image and model
              headers), every case run under /usr/bin/time: its max RSS and time go to F, one
              JSON object per program and a total (scripts/bench.d/budget.sh; issue 12's budget:
              no input below 10 MB may cost more than 1 GB or 10 s before it is refused)
Environment: BIN (programs), AVFACE_ROOT (checkout: schemas/, data/, tests/frames.py)."""
import atexit
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

ROOT = os.environ.get('AVFACE_ROOT', os.path.join(os.path.dirname(__file__), '..', '..'))
BIN = os.environ.get('BIN', os.path.join(ROOT, 'bin'))
sys.path.insert(0, os.path.join(ROOT, 'tests'))
from frames import TYPES, frame  # noqa: E402  (the independent writer)

NAMES = {v: k for k, v in TYPES.items()}
CASE_TIMEOUT = 20


# ---- schemas (parsed here, independently of tools/schemagen) ----

def load_schemas():
    kinds = {'u8': 'B', 'u16': 'H', 'u32': 'I', 'u64': 'Q', 'i16': 'h', 'i32': 'i', 'i64': 'q',
             'f32': 'f', 'f64': 'd', 'char': 'B'}
    out = {}
    d = os.path.join(ROOT, 'schemas')
    for fn in sorted(os.listdir(d)):
        if not fn.endswith('.frame'):
            continue
        name, fields = None, []
        for line in open(os.path.join(d, fn)):
            w = line.split()
            if not w or w[0].startswith('#') or w[0] == 'doc':
                continue
            if w[0] == 'type':
                name = w[1]
                continue
            m = re.match(r'(\w+)(?:\[(.*)\])?$', w[1])
            fields.append({'kind': w[0], 'code': kinds[w[0]], 'name': m.group(1),
                           'count': m.group(2), 'nonfinite': 'nonfinite' in w[3:5]})
        out[name] = fields
    return out


SCHEMAS = load_schemas()


def count_fields(tname):
    """Names of the fields that size an array of type tname (n_samples, width...)."""
    return {tok for f in SCHEMAS[tname] if f['count'] and not f['count'].isdigit()
            for tok in f['count'].split('*') if not tok.isdigit()}


def parse_payload(tname, payload):
    """Field values (lists for arrays) and the byte offset of each field's first element."""
    vals, offs, pos = {}, {}, 0
    for f in SCHEMAS[tname]:
        if f['count'] is None:
            n = 1
        elif f['count'].isdigit():
            n = int(f['count'])
        else:
            n = 1
            for tok in f['count'].split('*'):
                n *= int(tok) if tok.isdigit() else vals[tok]
        size = struct.calcsize('<' + f['code'])
        v = list(struct.unpack_from('<%d%s' % (n, f['code']), payload, pos))
        vals[f['name']] = v[0] if f['count'] is None else v
        offs[f['name']] = (pos, n, size)
        pos += n * size
    return vals, offs


def split_stream(data):
    """[(type, t_us, payload)] of a whole stream (our own valid output only)."""
    out, pos = [], 0
    while pos + 32 <= len(data):
        _, t, n, _, _, ts = struct.unpack_from('<HHIIQq', data, pos + 4)
        out.append((t, ts, data[pos + 32:pos + 32 + n]))
        pos += 32 + n
    return out


def join(frames, end=True):
    body = b''.join(frame(t, k, ts, p) for k, (t, ts, p) in enumerate(frames))
    if end:
        body += frame('END', len(frames), frames[-1][1] + 1 if frames else 0,
                      struct.pack('<Q', len(frames)))
    return body


# ---- base streams ----

def run(argv, stdin=b'', timeout=60):
    p = subprocess.run(argv, input=stdin, capture_output=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def build_bases(tmp):
    """Valid frames per type (without END), from the real programs where they run here."""
    b = {}
    rnd = random.Random(7)
    samples = [0.3 * ((k * 0.0625) % 1.0 - 0.5) + 0.01 * rnd.uniform(-1, 1) for k in range(3200)]
    audio = []
    for c in range(0, 3200, 400):
        chunk = samples[c:c + 400]
        audio.append((TYPES['AUDIO'], c * 1000000 // 16000,
                      struct.pack('<II', 16000, len(chunk)) + struct.pack('<%df' % len(chunk), *chunk)))
    b['AUDIO'] = audio
    rc, out, _ = run([os.path.join(BIN, 'plp-extract')], join(audio))
    b['PLP'] = [f for f in split_stream(out) if f[0] == TYPES['PLP']][:12] if rc == 0 else []
    rc, out, _ = run([os.path.join(BIN, 'dnn-pspp'), '--model',
                      os.path.join(ROOT, 'data', 'acoustic.model')], join(b['PLP']))
    b['PSPP'] = [f for f in split_stream(out) if f[0] == TYPES['PSPP']][:6] if rc == 0 else []
    b['LABEL'] = [(TYPES['LABEL'], 0, struct.pack('<III', 20000, 0, 3) + b'sil'),
                  (TYPES['LABEL'], 20000, struct.pack('<III', 30000, 0, 2) + b'aa')]
    w = [0.0] * 53
    w[17] = 0.4  # something open
    faces = [(TYPES['FACE'], 33333 * k, struct.pack('<4f3fI', 1, 0, 0, 0, 0, 0, 60, 53) +
              struct.pack('<53f', *[x * (1 + 0.1 * k) for x in w])) for k in range(3)]
    b['FACE'] = faces
    rc, out, _ = run([os.path.join(BIN, 'render'), '--width', '64', '--height', '48'],
                     join(faces))
    cd = split_stream(out) if rc == 0 else []
    b['COLOR'] = [f for f in cd if f[0] == TYPES['COLOR']]
    b['DEPTH'] = [f for f in cd if f[0] == TYPES['DEPTH']]
    pts = []
    for i in range(68):
        pts += [20 + 24 * (i % 9) / 8.0, 14 + 20 * (i // 9) / 7.0]
    b['LANDMARKS'] = [(TYPES['LANDMARKS'], ts, struct.pack('<If4fI', 0, 0.9, 16, 10, 32, 28, 68) +
                       struct.pack('<136f', *pts) + struct.pack('<68f', *([0.9] * 68)))
                      for (_, ts, _) in b['COLOR']]
    rc, out, _ = run([os.path.join(BIN, 'mlfit')],
                     join(sorted(b['COLOR'] + b['DEPTH'] + b['LANDMARKS'], key=lambda f: f[1])))
    b['FIT'] = [f for f in split_stream(out) if f[0] == TYPES['FIT']] if rc == 0 else []
    b['MOUTH'] = [(TYPES['MOUTH'], ts, struct.pack('<fffII', 0.8, 0.7, 0.5, 0, 53) +
                   struct.pack('<53f', *w)) for (_, ts, _) in faces]
    b['MARKERS'] = [(TYPES['MARKERS'], 0, struct.pack('<I', 2) + struct.pack('<6f', 1, 2, 3, 4, 5, 6) +
                     struct.pack('<2f', 0.1, 0.1))]
    return b


# ---- programs: what each consumes, how it is called, an option of each kind to break ----

def programs(tmp):
    model = os.path.join(ROOT, 'data', 'acoustic.model')
    od = os.path.join(tmp, 'objdir')
    os.makedirs(od, exist_ok=True)
    return [
        # name, argv, consumed types, a numeric option (for bad values)
        ('plp-extract', [], ['AUDIO'], '--window-frames'),
        ('dnn-pspp', ['--model', model], ['PLP'], None),
        ('facemark', [], ['COLOR'], '--outline-conf'),
        ('mlfit', [], ['COLOR', 'DEPTH', 'LANDMARKS'], '--iterations'),
        ('lipregress', [], ['PSPP', 'FIT'], '--alpha'),
        ('compose', [], ['FIT', 'MOUTH'], '--prior'),
        ('render', ['--width', '32', '--height', '24'], ['FACE'], '--wall-cm'),
        ('mlshape', ['--out-dir', od], ['FACE'], '--id-sigma'),
        ('face2csv', [], ['FACE'], None),
        ('speech-augment', ['--gain', '3'], ['AUDIO', 'LABEL'], '--speed'),
        ('pspp-eval', ['--model', model], ['PSPP', 'LABEL'], None),
        ('framecat', ['--validate'], ['AUDIO', 'PLP', 'PSPP', 'COLOR', 'DEPTH', 'LANDMARKS',
                                      'FIT', 'MOUTH', 'FACE', 'MARKERS', 'LABEL'], None),
        ('framecat-show', ['--json'], ['AUDIO', 'FACE', 'LABEL'], None),
        ('framecat-show', ['--count'], ['PSPP', 'FIT', 'MOUTH', 'LANDMARKS'], None),
        ('vmc-send', ['--port', '9'], ['FACE'], '--max-rate'),
        ('aveval', ['--reference', os.path.join(tmp, 'ref.frames')], ['FACE'], '--yaw-deg'),
        ('dnn-align', ['--text', 'a'], ['PSPP'], None),
        ('dnn-train', ['-o', os.path.join(tmp, 'train.model'), '--epochs', '1', '--hidden', '8'],
         ['PLP', 'LABEL'], '--lr'),
    ]


# framecat --json / --count show or count frames without using their values.
SHOW_ONLY = {'framecat-show'}
# Programs whose stdout is text, not frames (not checked with framecat --validate).
TEXT_OUT = {'framecat', 'face2csv', 'pspp-eval', 'aveval', 'tflite-info', 'facemesh-info'}


def flip(p, off, fmt, value):
    b = bytearray(p)
    struct.pack_into('<' + fmt, b, off, value)
    return bytes(b)


def cases_for(prog, argv, types, numopt, bases, rnd):
    """(class, label, argv, stdin bytes, allowed exit codes, stderr regex or None)."""
    frames = sorted([f for t in types for f in bases.get(t, [])], key=lambda f: f[1])
    good = join(frames)
    P = [prog.replace('-show', '')] + argv
    yield ('valid', 'valid', P, good, {0}, None)
    yield ('empty', 'empty', P, b'', {1}, 'without END')
    yield ('random', 'random', P, bytes(rnd.getrandbits(8) for _ in range(300)), {1}, None)
    yield ('random', 'random_magic', P, b'AVFR' + bytes(rnd.getrandbits(8) for _ in range(200)),
           {1}, None)
    cut = len(good) - 8 - 32 - max(1, len(frames[-1][2]) // 2)
    yield ('truncated', 'truncated_mid_frame', P, good[:cut], {1}, 'truncated')
    yield ('truncated', 'truncated_header', P, good[:40], {1}, 'truncated')
    yield ('noend', 'no_end', P, join(frames, end=False), {1}, 'without END')
    yield ('noend', 'cut_after_first', P, join(frames[:1], end=False), {1}, 'without END')
    # (a program may also refuse the first part on its own terms first: exit 1 either way)
    yield ('noend', 'data_after_end', P, join(frames[:1]) + frame(frames[0][0], 0, frames[0][1] + 5, frames[0][2]),
           {1}, None)
    bad = bytearray(good)
    bad[32 + len(frames[0][2]) // 2] ^= 0x55
    yield ('corrupt', 'crc_mismatch', P, bytes(bad), {1}, 'CRC')
    yield ('corrupt', 'bad_end_payload', P, join(frames, end=False) + frame('END', len(frames), 0, b'xy'),
           {1}, 'END frame')
    yield ('corrupt', 'bad_version', P, frame(frames[0][0], 0, 0, frames[0][2], version=9) + good,
           {1}, 'version')
    yield ('order', 'unknown_type_passes', P,
           join([(4242, frames[0][1], b'opaque')] + frames), {0}, None)
    if len(frames) > 1:
        yield ('order', 'reversed_times', P, join(frames[::-1]), {0, 1}, None)
    yield ('order', 'two_utterances', P, join(frames) + join(frames), {0, 1}, None)
    other = [t for t in ('AUDIO', 'FACE', 'PLP') if t not in types and bases.get(t)]
    if other:
        yield ('order', 'wrong_types_only', P, join(bases[other[0]]), {0, 1}, None)
    # values: every float field of every consumed type, NaN/Inf/-Inf at first and last element
    for t in types:
        src = bases.get(t)
        if not src:
            continue
        k = next(i for i, f in enumerate(frames) if f[0] == TYPES[t])
        vals, offs = parse_payload(t, frames[k][2])
        for f in SCHEMAS[t]:
            off, n, size = offs[f['name']]
            if f['kind'] in ('f32', 'f64') and n > 0:
                for which, e in (('first', 0), ('middle', n // 2), ('last', n - 1)):
                    if (which == 'last' and n == 1) or (which == 'middle' and n < 3):
                        continue
                    for vname, v in (('nan', float('nan')), ('inf', float('inf')), ('-inf', float('-inf'))):
                        p = flip(frames[k][2], off + e * size, f['code'], v)
                        fr = frames[:k] + [(frames[k][0], frames[k][1], p)] + frames[k + 1:]
                        want = ({0}, None) if f['nonfinite'] else \
                            ({1}, '%s field %s(\\[%d\\])? is (NaN|[+-]Inf)' % (t, f['name'], e))
                        if prog in SHOW_ONLY:  # shows values (null in JSON), does not use them
                            want = ({0}, None)
                        yield ('nonfinite', '%s.%s[%s]=%s' % (t, f['name'], which, vname), P,
                               join(fr), want[0], want[1])
                    p = flip(frames[k][2], off + e * size, f['code'], 3e38)
                    fr = frames[:k] + [(frames[k][0], frames[k][1], p)] + frames[k + 1:]
                    yield ('huge', '%s.%s[%s]=3e38' % (t, f['name'], which), P, join(fr), {0, 1}, None)
            elif f['count'] is None and f['name'] in count_fields(t):
                p = flip(frames[k][2], off, f['code'], (1 << (8 * size)) - 1)
                fr = frames[:k] + [(frames[k][0], frames[k][1], p)] + frames[k + 1:]
                counted = ({0}, None) if prog in SHOW_ONLY and argv[:1] == ['--count'] else ({1}, 'payload')
                yield ('count', '%s.%s=max' % (t, f['name']), P, join(fr), counted[0], counted[1])
                if vals[f['name']] > 0:
                    p = flip(frames[k][2], off, f['code'], vals[f['name']] - 1)
                    fr = frames[:k] + [(frames[k][0], frames[k][1], p)] + frames[k + 1:]
                    yield ('count', '%s.%s=n-1' % (t, f['name']), P, join(fr), counted[0], counted[1])
    if METER['on']:  # --budget: large inputs, each below 10 MB
        yield ('large', 'random_10mb', P, BIG['random'], {1}, None)
        hdr = frame(frames[0][0], 0, frames[0][1], b'')
        for name, n in (('frame_len_4g', 0xffffffff), ('frame_len_64m_cut', 64 << 20)):
            h = bytearray(hdr)
            struct.pack_into('<I', h, 8, n)
            yield ('large', name, P, bytes(h) + BIG['random'][:10 << 20], {1}, None)
        for label, extra, codes in LARGE_OPTIONS.get(prog, []):
            yield ('large', label, P + extra, good, codes, None)
        unknown = frame(4242, 0, frames[0][1], b'x' * 4000)
        yield ('large', 'unknown_frames_10mb', P,
               join([(4242, frames[0][1], b'x' * 4000)] * ((10 << 20) // len(unknown)) + frames),
               {0, 1}, None)
    # options
    yield ('option', 'unknown_option', P + ['--no-such-option'], good, {2}, None)
    yield ('option', 'stray_argument', P + ['--'] if prog == 'framecat' else P + ['stray'], good,
           {1, 2}, None)
    if numopt:
        for v in ('nan', 'inf', '1e999', '-1e30', 'abc', ''):
            yield ('option', '%s=%s' % (numopt, v or 'empty'), P + [numopt, v], good, {2}, None)
        yield ('option', '%s_missing_value' % numopt, P + [numopt], good, {2}, None)


def file_programs(tmp, bases):
    """Programs that read a file named on the command line: (name, argv with '{}' for the file,
    stdin, a good file). Their cases break the file."""
    import wave
    wav = os.path.join(tmp, 'good.wav')
    with wave.open(wav, 'wb') as w:
        w.setnchannels(1), w.setsampwidth(2), w.setframerate(16000)
        w.writeframes(b''.join(struct.pack('<h', (k * 37) % 2000 - 1000) for k in range(4000)))
    plp = join(bases['PLP']) if bases.get('PLP') else b''
    data = lambda *p: os.path.join(ROOT, *p)  # noqa: E731
    return [
        ('wav2frames', ['{}'], b'', wav),
        ('tflite-info', ['{}'], b'', data('tests', 'data', 'tiny.tflite')),
        ('dnn-pspp', ['--model', '{}'], plp, data('data', 'acoustic.model')),
        ('pspp-eval', ['--model', '{}'],
         join(sorted(bases['PSPP'] + bases['LABEL'], key=lambda f: f[1])) if bases.get('PSPP') else b'',
         data('data', 'acoustic.model')),
        ('mlshape', ['--model', '{}', '-o', os.path.join(tmp, 'x.obj')], b'', data('data', 'face.model')),
        ('render', ['--model', '{}', '--width', '32', '--height', '24'],
         join(bases['FACE']) if bases.get('FACE') else b'', data('data', 'face.model')),
        ('framecat', ['--validate', '{}'], b'', None),
        ('kinect-grab', ['--replay', '{}'], b'', None),
        ('facemesh-info', ['{}'], b'', data('tests', 'data', 'render_golden.png')),
        ('facemesh-info', ['--video', '{}'], b'',
         data('tests', 'fuzz', 'corpus', 'media', 'tiny.mp4')),
    ]


def file_cases(prog, argv, stdin, good, tmp, rnd):
    d = os.path.join(tmp, 'files', prog)
    os.makedirs(d, exist_ok=True)

    def put(name, content):
        path = os.path.join(d, name)
        with open(path, 'wb') as fh:
            fh.write(content)
        return path

    def sub(path):
        return [prog] + [path if a == '{}' else a for a in argv]
    if good:
        yield ('valid', 'valid', sub(good), stdin, {0}, None)
        body = open(good, 'rb').read()
        yield ('file', 'truncated_half', sub(put('half', body[:len(body) // 2])), stdin, {1}, None)
        yield ('file', 'truncated_64', sub(put('head64', body[:64])), stdin, {1}, None)
        for k in range(3):
            b = bytearray(body)
            for _ in range(8):
                b[rnd.randrange(len(b))] = rnd.getrandbits(8)
            yield ('file', 'mutated_%d' % k, sub(put('mut%d' % k, bytes(b))), stdin, {0, 1}, None)
    yield ('file', 'empty_file', sub(put('empty', b'')), stdin, {1}, None)
    yield ('file', 'random_file', sub(put('random', bytes(rnd.getrandbits(8) for _ in range(4096)))),
           stdin, {1}, None)
    yield ('file', 'directory', sub(d), stdin, {1}, None)
    yield ('file', 'missing', sub(os.path.join(d, 'no-such-file')), stdin, {1}, None)
    if METER['on']:  # --budget: large files, each below 10 MB
        yield ('large', 'random_file_10mb', sub(put('random10', BIG['random'])), stdin, {1}, None)
        yield ('large', 'zeros_file_10mb', sub(put('zeros10', BIG['zeros'])), stdin, {1}, None)
        if good and good.endswith('.model') and 'acoustic' in good:
            body = bytearray(open(good, 'rb').read())
            struct.pack_into('<I', body, 36, 16384)  # dims[1]: the first hidden layer
            struct.pack_into('<I', body, len(body) - 4, zlib.crc32(bytes(body[:-4])) & 0xffffffff)
            yield ('large', 'model_hidden_16384', sub(put('wide.model', bytes(body))), stdin, {1}, None)
        if good and good.endswith('.tflite'):
            body = bytearray(open(good, 'rb').read())
            at = body.find(struct.pack('<5i', 4, 1, 4, 4, 2))  # the input's shape vector
            if at >= 0:
                struct.pack_into('<4i', body, at + 4, 65536, 65536, 65536, 65536)
                yield ('large', 'tflite_dims_65536', sub(put('huge.tflite', bytes(body))), stdin, {0, 1}, None)
        if prog == 'kinect-grab':
            for side in (20000, 4000):  # refused by camera.json / by the PNG's own size
                rec = os.path.join(d, 'rec%d' % side)
                os.makedirs(os.path.join(rec, 'color'), exist_ok=True)
                open(os.path.join(rec, 'camera.json'), 'w').write(
                    '{"width":%d,"height":%d,"fx":500,"fy":500,"cx":0,"cy":0}\n' % (side, side))
                open(os.path.join(rec, 'video.txt'), 'w').write('0 0 color/000000.png -\n')
                with open(os.path.join(rec, 'color', '000000.png'), 'wb') as fh:
                    fh.write(png_header(side, side) + BIG['random'][:1 << 20])
                yield ('large', 'recording_png_%dx%d' % (side, side), sub(rec), stdin, {1}, None)
        if prog == 'facemesh-info' and '--video' not in argv:
            yield ('large', 'png_16384x16384_1mb', sub(put('big.png', png_header(16384, 16384) +
                                                           BIG['random'][:1 << 20])), stdin, {1}, None)
    if prog == 'wav2frames':
        hdr = open(good, 'rb').read()[:44]
        yield ('file', 'header_only_wav', sub(put('hdr.wav', hdr[:40] + struct.pack('<I', 0))),
               stdin, {1}, 'no audio samples')
        yield ('file', 'truncated_wav', sub(put('cut.wav', open(good, 'rb').read()[:3000])),
               stdin, {1}, 'truncated')
    if prog == 'facemesh-info' and '--video' not in argv:
        huge = os.path.join(ROOT, 'tests', 'fuzz', 'corpus', 'png', 'huge_header.png')
        yield ('file', 'png_20000x20000_header', sub(huge), stdin, {1}, 'over the limit')
        # every image file of fuzz_cv_image's seeds (BMP, TIFF, WebP, netpbm, JPEG 2000, Sun
        # raster, JPEG, huge headers, the DICOM files whose GDCM decoder aborted): a small image
        # decodes (exit 0: no face in it), a huge header or a DICOM file is refused in one line
        seeds = os.path.join(ROOT, 'tests', 'fuzz', 'corpus', 'cv_image')
        for name in sorted(os.listdir(seeds)):
            codes, want = {0}, None
            if name.startswith('dicom_'):
                codes, want = {1}, 'is not an image avface reads'
            elif name.startswith(('huge_', 'wide_')):  # over the size limit, or cut short
                codes = {1}
            yield ('file', 'image_' + name.replace('.', '_'), sub(os.path.join(seeds, name)),
                   stdin, codes, want)
    if prog == 'framecat':
        for name, content in (('cut', join(bases_cache['AUDIO'], end=False)),
                              ('badend', join(bases_cache['AUDIO'], end=False) + frame('END', 8, 0, b'x'))):
            yield ('file', 'stream_' + name, sub(put(name, content)), stdin, {1}, None)
    if prog == 'kinect-grab':
        # a recording whose colour frame is a DICOM file (OpenCV's GDCM decoder aborted on it;
        # lib/recording reads PNG and OpenEXR frames only)
        rec = os.path.join(d, 'dicomrec')
        os.makedirs(os.path.join(rec, 'color'), exist_ok=True)
        open(os.path.join(rec, 'camera.json'), 'w').write(
            '{"width":16,"height":12,"fx":20,"fy":20,"cx":8,"cy":6}\n')
        open(os.path.join(rec, 'video.txt'), 'w').write('0 0 color/000000.png -\n')
        seed = os.path.join(ROOT, 'tests', 'fuzz', 'corpus', 'cv_image', 'dicom_gdcm_assert_1.bin')
        with open(os.path.join(rec, 'color', '000000.png'), 'wb') as fh:
            fh.write(open(seed, 'rb').read())
        yield ('file', 'recording_dicom_frame', sub(rec), stdin, {1}, 'neither a PNG nor an OpenEXR')
        empty = os.path.join(d, 'emptyrec')
        os.makedirs(empty, exist_ok=True)
        yield ('file', 'empty_recording', sub(empty), stdin, {1}, None)
        rec = os.path.join(d, 'rec')
        os.makedirs(os.path.join(rec, 'video.txt'), exist_ok=True)
        open(os.path.join(rec, 'camera.json'), 'w').write('{"width":20000,"height":20000,"fx":1,"fy":1,"cx":0,"cy":0}\n')
        yield ('file', 'video_txt_is_dir_huge_camera', sub(rec), stdin, {1}, None)


bases_cache = {}
# --budget: options asking for huge sizes (refused from the numbers, or, near the caps,
# accepted: what they cost is measured either way).
LARGE_OPTIONS = {
    'render': [('size_16384x16384', ['--width', '16384', '--height', '16384'], {2})],
    'dnn-pspp': [('random_net_over_cap', ['--random-net', '16384,16384'], {2}),
                 ('random_net_near_cap', ['--random-net', '9000,9000'], {0, 1})],
    # 9000,9000 (83 M weights, under the parameter cap) is over the 900 MiB training-memory
    # cap (dnn_train_bytes) since b98fdd3; 6500,6500 (44 M) is under both and trains
    'dnn-train': [('hidden_over_cap', ['--hidden', '16384,16384'], {2}),
                  ('hidden_over_memory_cap', ['--hidden', '9000,9000'], {2}),
                  ('hidden_near_cap', ['--hidden', '6500,6500'], {0, 1})],
}
# --budget's large inputs, made once: 10 MB (just below) of random bytes and of zeros.
BIG = {}


def png_header(w, h):
    """A PNG signature and IHDR chunk (8-bit RGB, valid CRC) claiming w x h; no pixels."""
    ihdr = b'IHDR' + struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0)
    return (b'\x89PNG\r\n\x1a\n' + struct.pack('>I', 13) + ihdr +
            struct.pack('>I', zlib.crc32(ihdr) & 0xffffffff))


# --budget: (rss_kb, elapsed_s, cpu_s) of the last check()'s program run, or None.
METER = {'on': False, 'last': None}


def check(prog, argv, stdin, codes, want, tmp):
    prog = argv[0]
    exe = [os.path.join(BIN, argv[0])] + argv[1:]
    tfile = os.path.join(tmp, 'time.out')
    if METER['on']:
        exe = ['/usr/bin/time', '-f', 'budget %M %e %U %S', '-o', tfile] + exe
        METER['last'] = None
    # own session, so that a timeout ends the program too, not only /usr/bin/time
    proc = subprocess.Popen(exe, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        out, errb = proc.communicate(stdin, timeout=CASE_TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        proc.communicate()
        if METER['on']:
            METER['last'] = (0, float(CASE_TIMEOUT), float(CASE_TIMEOUT))
        return 'timed out after %d s' % CASE_TIMEOUT
    p = subprocess.CompletedProcess(exe, proc.returncode, out, errb)
    if METER['on']:
        for ln in open(tfile).read().splitlines():
            w = ln.split()
            if w[:1] == ['budget']:
                METER['last'] = (int(w[1]), float(w[2]), float(w[3]) + float(w[4]))
            elif ln.startswith('Command terminated by signal'):
                p.returncode = 128 + int(w[-1])
    rc, err = p.returncode, p.stderr.decode('utf-8', 'replace')
    lines = err.splitlines()
    if rc < 0 or rc >= 128:
        return 'killed by signal %d' % (-rc if rc < 0 else rc - 128)
    if rc not in codes:
        return 'exit %d, want %s (%s)' % (rc, '/'.join(map(str, sorted(codes))), err.strip()[:200])
    if rc != 0:
        if len(lines) != 1:
            return 'stderr has %d lines, want 1: %s' % (len(lines), err[:300].replace('\n', ' | '))
        if not re.match(r'^%s: \S' % re.escape(prog), lines[0]):
            return "stderr '%s' is not 'PROG: message'" % lines[0][:200]
        if want and not re.search(want, lines[0]):
            return "stderr '%s' does not match '%s'" % (lines[0][:200], want)
        if re.search(r': $', lines[0]):
            return "stderr '%s' has an empty reason" % lines[0][:200]
    else:
        for ln in lines:
            if not ln.startswith(prog + ': '):
                return "stderr line '%s' is not 'PROG: message'" % ln[:200]
    if p.stdout and prog not in TEXT_OUT and '--help' not in argv:
        path = os.path.join(tmp, 'out.frames')
        with open(path, 'wb') as fh:
            fh.write(p.stdout)
        v = subprocess.run([os.path.join(BIN, 'framecat'), '--validate', '--partial', path],
                           capture_output=True, timeout=CASE_TIMEOUT)
        if v.returncode != 0:
            return 'stdout is not valid frames: %s' % v.stderr.decode('utf-8', 'replace').strip()[:200]
    return None


def main():
    args = sys.argv[1:]
    sample, only, listing, budget_out, classes = None, None, False, None, None
    while args:
        a = args.pop(0)
        if a == '--sample':
            sample = int(args.pop(0))
        elif a == '--only':
            only = set(args.pop(0).split(','))
        elif a == '--class':
            classes = set(args.pop(0).split(','))
        elif a == '--list':
            listing = True
        elif a == '--budget':
            budget_out = args.pop(0)
            METER['on'] = True
            global CASE_TIMEOUT
            CASE_TIMEOUT = 120  # the budget is CPU time; a loaded machine stretches the wall
            big = random.Random(10).getrandbits(8 * ((10 << 20) - 4096)).to_bytes((10 << 20) - 4096, 'little')
            BIG.update(random=big, zeros=bytes(len(big)))
        else:
            sys.exit('badinput.py: unknown argument %s' % a)
    tmp = tempfile.mkdtemp(prefix='badinput-')
    # ~200 MB of base streams and files: removed however the run ends (BADINPUT_KEEP=1 keeps them
    # to reproduce a case by hand)
    if not os.environ.get('BADINPUT_KEEP'):
        atexit.register(shutil.rmtree, tmp, True)
    bases = build_bases(tmp)
    with open(os.path.join(tmp, 'ref.frames'), 'wb') as fh:  # aveval --reference
        fh.write(join(bases['FACE']))
    rnd = random.Random(12)
    matrix = []
    skipped = []
    for prog, argv, types, numopt in programs(tmp):
        if only and prog not in only:
            continue
        missing = [t for t in types if not bases.get(t)]
        if missing and len(missing) == len(types):
            skipped.append((prog, 'no base stream of %s here' % ','.join(missing)))
            continue
        cs = list(cases_for(prog, argv, types, numopt, bases, rnd))
        matrix.append((prog, cs))
    bases_cache.update(bases)
    for prog, argv, stdin, good in file_programs(tmp, bases):
        if only and prog not in only:
            continue
        cs = list(file_cases(prog, argv, stdin, good, tmp, rnd))
        if cs[0][0] != 'valid':  # no good file: the first case stands in for the run check
            cs.insert(0, ('valid', 'help', [prog, '--help'], b'', {0}, None))
        matrix.append((prog + '-file' + ('-video' if '--video' in argv else ''), cs))
    total = sum(len(cs) for _, cs in matrix)
    if listing:
        for prog, cs in matrix:
            for c in cs:
                print('%s %s %s' % (prog, c[0], c[1]))
        print('%d cases' % total, file=sys.stderr)
        return
    for prog, why in skipped:
        print('SKIP badinput_%s: %s' % (prog, why))
    fails = 0
    meters = {}
    for prog, cs in matrix:
        tag = prog.replace('-show', '') + ('_' + cs[0][2][1].lstrip('-') if prog.startswith('framecat') and len(cs[0][2]) > 1 else '')
        # The program must run cleanly on the valid base stream, else its cases test nothing.
        cls, label, argv, stdin, codes, want = cs[0]
        why = check(prog, argv, stdin, codes, want, tmp)
        if why:
            print('SKIP badinput_%s: does not run on a valid stream here (%s)' % (tag, why[:200]))
            continue
        pick = cs
        if classes:
            pick = [c for c in cs if c[0] in classes]
        if sample and total > sample:
            step = total / float(sample)
            # evenly over the whole matrix, offset per program so that each keeps every class
            pick = [c for i, c in enumerate(cs) if int((i + len(tag)) % step) == 0 or c[0] in ('empty', 'noend')]
        for cls, label, argv, stdin, codes, want in pick:
            why = check(prog, argv, stdin, codes, want, tmp)
            name = 'badinput_%s_%s' % (tag, re.sub(r'[^A-Za-z0-9_.=\[\]+-]', '_', label))
            if why:
                fails += 1
                print('FAIL %s: %s' % (name, why))
            else:
                print('PASS %s' % name)
            if METER['on'] and METER['last'] and cls != 'valid':
                meters.setdefault(tag, []).append((label, len(stdin)) + METER['last'])
            sys.stdout.flush()
        if budget_out:  # after every program, so that a run stopped early keeps its figures
            write_budget(budget_out, meters)
    print('badinput: %d cases in the matrix, %d failed' % (total, fails), file=sys.stderr)
    if budget_out:
        write_budget(budget_out, meters)


RSS_BUDGET_KB, TIME_BUDGET_S = 1 << 20, 10.0


def write_budget(path, meters):
    """One JSON line per program (its bad-input cases: max RSS, max elapsed and CPU time, the
    worst cases, how many over the budget), then the total."""
    import json
    lines, allc = [], []
    for tag in sorted(meters):
        ms = meters[tag]
        allc += [(tag,) + m for m in ms]
        rss = max(ms, key=lambda m: m[2])
        el = max(ms, key=lambda m: m[3])
        cpu = max(ms, key=lambda m: m[4])
        over = [m[0] for m in ms if m[2] > RSS_BUDGET_KB or m[4] > TIME_BUDGET_S]
        lines.append({'name': 'budget', 'program': tag, 'cases': len(ms),
                      'max_rss_mb': round(rss[2] / 1024.0, 1), 'max_rss_case': rss[0],
                      'max_elapsed_s': el[3], 'max_elapsed_case': el[0],
                      'max_cpu_s': round(cpu[4], 2), 'max_cpu_case': cpu[0],
                      'over_budget': len(over), 'over_cases': over[:5]})
    if allc:
        rss = max(allc, key=lambda m: m[3])
        cpu = max(allc, key=lambda m: m[5])
        lines.append({'name': 'budget', 'program': 'ALL', 'programs': len(meters),
                      'cases': len(allc), 'max_rss_mb': round(rss[3] / 1024.0, 1),
                      'max_rss_case': '%s %s' % rss[:2], 'max_cpu_s': round(cpu[5], 2),
                      'max_cpu_case': '%s %s' % cpu[:2],
                      'over_budget': sum(l['over_budget'] for l in lines),
                      'budget': '1 GB RSS, 10 s CPU per case'})
    with open(path, 'w') as fh:
        for l in lines:
            fh.write(json.dumps(l) + '\n')


if __name__ == '__main__':
    main()
