"""Earth's archive: a file and a record per bundle, whole or not at all, the same after a repeat."""

from fsw.dtn.bundle import BundleFlag, CreationTimestamp, endpoint, make_bundle
from fsw.earth.archive import Archive

T0 = 800_000_000_000


def bundle(service="science", sequence=0, flags=0):
    return make_bundle(endpoint("cobot-4", "lab"), endpoint("earth", service), b"spectrum %d" % sequence,
                       CreationTimestamp(T0, sequence), 3_600_000, flags=flags)


def test_each_bundle_is_a_payload_file_and_a_record_by_service_and_source(tmp_path):
    archive = Archive(tmp_path)
    first = archive.put(bundle(), T0 + 5000)
    archive.put(bundle(sequence=1), T0 + 6000)
    archive.put(bundle("logs"), T0 + 7000)
    assert first.file == f"science/cobot-4/{T0}-0.bin"
    assert (tmp_path / first.file).read_bytes() == b"spectrum 0"
    assert [(r.sequence, r.arrived_ms - r.created_ms) for r in archive.records("science")] == [(0, 5000), (1, 6000)]
    assert len(archive.records()) == 3 and not list(tmp_path.glob("**/*.part"))


def test_a_repeated_delivery_rewrites_the_same_files(tmp_path):
    archive = Archive(tmp_path)
    archive.put(bundle(), T0 + 5000)
    archive.put(bundle(), T0 + 9000)  # delivered again after a crash before the agent remembered it
    (record,) = archive.records()
    assert record.arrived_ms == T0 + 9000


def test_status_reports_go_under_reports(tmp_path):
    record = Archive(tmp_path).put(bundle("", flags=BundleFlag.ADMIN_RECORD), T0)
    assert record.file.startswith("reports/cobot-4/")
