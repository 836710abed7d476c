def add_native_loader3(fmus):
    return False
def loader3_hash():
    return ""
