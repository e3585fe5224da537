from rapidbaxter.model import load_description, meshes


def test_meshes_convert_once_into_the_user_cache_keyed_by_content(tmp_path, monkeypatch):
    monkeypatch.setenv("RAPIDBAXTER_CACHE", str(tmp_path))
    source = load_description().package_dir / "meshes" / "head" / "H0.DAE"
    first = meshes.converted_mesh(source, decimate=True)
    assert first.parent == tmp_path / "meshes" and first.suffix == ".stl"
    mtime = first.stat().st_mtime_ns
    assert meshes.converted_mesh(source, decimate=True) == first  # reused, not rewritten
    assert first.stat().st_mtime_ns == mtime
    # Another setting is another cache entry; a changed source is too.
    assert meshes.converted_mesh(source, decimate=False) != first
    copy = tmp_path / "H0.DAE"
    copy.write_bytes(source.read_bytes().replace(b"<asset>", b"<asset> ", 1))
    assert meshes.converted_mesh(copy, decimate=True).name != first.name
    assert not list(tmp_path.glob("meshes/*.tmp*"))
